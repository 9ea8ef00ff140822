flexspline:
  rho_a: big
