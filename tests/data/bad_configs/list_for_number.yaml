flexspline:
  gamma_deg: [10, 12]
