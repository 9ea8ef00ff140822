gear: {w0: 0.32}
tolerance:
  parameters:
    gear.w0_coefficient: {sd: 0.01}
