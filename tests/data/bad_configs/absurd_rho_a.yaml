flexspline:
  rho_a: 1.0e9
