optimise:
  objectives: [backlash_mean_um, least_gap_um@p1]
