optimise:
  variables:
    rho_a: [0.8, 0.5]
