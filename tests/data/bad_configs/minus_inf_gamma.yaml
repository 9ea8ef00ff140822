flexspline:
  gamma_deg: -.inf
