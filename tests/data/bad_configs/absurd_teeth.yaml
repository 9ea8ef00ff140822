gear:
  z_flexspline: 1000000000
  z_circular: 1000000002
