flexspline:
  rho_f: 0.0
