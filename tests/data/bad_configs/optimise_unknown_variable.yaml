optimise:
  variables:
    module: [0.2, 0.5]
