tolerance:
  parameters:
    gamma_deg: {sd: 0.02, plus_minus: 0.05}
