flexspline:
  rho_f: {value: 0.62}
