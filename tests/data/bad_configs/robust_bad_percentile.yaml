tolerance:
  parameters:
    rho_a: {sd: 0.002}
optimise:
  objectives: [backlash_mean_um, least_gap_um@p150]
