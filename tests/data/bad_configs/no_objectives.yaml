optimise:
  objectives: []
