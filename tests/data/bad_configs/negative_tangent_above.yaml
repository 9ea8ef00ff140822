flexspline:
  tangent_above: -0.15
