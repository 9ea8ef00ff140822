flexspline:
  rho_c: 0.62
