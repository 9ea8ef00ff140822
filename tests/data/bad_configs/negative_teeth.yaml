gear:
  z_flexspline: -160
