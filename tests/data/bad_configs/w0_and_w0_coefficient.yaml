gear:
  w0: 0.32
  w0_coefficient: 1.0
