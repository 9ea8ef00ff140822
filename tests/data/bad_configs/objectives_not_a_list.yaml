optimise:
  objectives: backlash_mean_um
