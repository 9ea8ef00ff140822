optimise:
  variables:
    rho_a: [.nan, 0.8]
