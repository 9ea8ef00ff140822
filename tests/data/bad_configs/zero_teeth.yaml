gear:
  z_flexspline: 0
  z_circular: 2
