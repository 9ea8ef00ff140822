tolerance:
  parameters:
    gamma_deg: {}
