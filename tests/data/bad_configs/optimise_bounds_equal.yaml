optimise:
  variables:
    gamma_deg: [10, 10]
