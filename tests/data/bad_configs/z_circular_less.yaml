gear:
  z_flexspline: 162
  z_circular: 160
