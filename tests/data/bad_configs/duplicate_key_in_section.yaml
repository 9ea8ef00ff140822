flexspline:
  rho_a: 0.62
  rho_f: 0.62
  rho_a: 0.70
