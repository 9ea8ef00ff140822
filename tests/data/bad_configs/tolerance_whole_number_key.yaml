tolerance:
  parameters:
    gear.z_flexspline: {sd: 1}
