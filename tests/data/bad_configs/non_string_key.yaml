gear:
  1: 0.32
