gear:
  w0_coefficient: 0
