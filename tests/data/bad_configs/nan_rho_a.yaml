flexspline:
  rho_a: .nan
