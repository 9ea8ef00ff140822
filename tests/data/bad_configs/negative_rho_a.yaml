flexspline:
  rho_a: -0.62
