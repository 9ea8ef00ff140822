optimise:
  variables:
    gamma_deg: [-95, 10]
