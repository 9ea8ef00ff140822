gear: {module: 0.32, z_flexspline: 160
flexspline:
  rho_a: 0.62
