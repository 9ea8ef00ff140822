flexspline:
  gamma_deg: -90
