gear:
  - module: 0.32
  - z_flexspline: 160
