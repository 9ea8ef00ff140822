flexspline:
  thickness_ratio: 1.0
