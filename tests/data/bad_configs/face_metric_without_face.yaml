optimise:
  objectives: [backlash_working_mean_um, interference_margin_um@face]
