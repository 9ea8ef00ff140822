flexspline:
  r1: 0.6
