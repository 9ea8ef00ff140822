gear:
  module: 0.32
  z_flexspline: 8
  z_circular: 60
  w0_coefficient: 10
