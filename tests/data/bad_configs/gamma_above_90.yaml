flexspline:
  gamma_deg: 95
