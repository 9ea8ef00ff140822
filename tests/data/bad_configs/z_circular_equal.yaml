gear:
  z_flexspline: 160
  z_circular: 160
