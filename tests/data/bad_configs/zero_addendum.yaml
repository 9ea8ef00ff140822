flexspline:
  addendum: 0
