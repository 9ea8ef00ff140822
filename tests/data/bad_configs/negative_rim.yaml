flexspline:
  rim: -1.6
