optimise:
  objectives: [backlash_std_um, backlash_std_um]
