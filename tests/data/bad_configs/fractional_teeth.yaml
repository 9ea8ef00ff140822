gear:
  z_flexspline: 160.5
