gear:
  z_circular: 162.0
