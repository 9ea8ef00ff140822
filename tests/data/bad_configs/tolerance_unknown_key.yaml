tolerance:
  parameters:
    flexspline.rho_z: {sd: 0.002}
