flexspline:
  rho_f: 1e400
