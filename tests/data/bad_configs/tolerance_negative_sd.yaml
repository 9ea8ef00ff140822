tolerance:
  parameters:
    rho_a: {sd: -0.002}
