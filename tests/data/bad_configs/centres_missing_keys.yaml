flexspline:
  construction: centres
  r1: 0.6
