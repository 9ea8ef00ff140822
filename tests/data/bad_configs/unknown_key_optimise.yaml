optimise:
  objective: [backlash_mean_um]
