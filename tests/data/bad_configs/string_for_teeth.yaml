gear:
  z_flexspline: one hundred sixty
