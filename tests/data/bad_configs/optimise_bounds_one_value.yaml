optimise:
  variables:
    rho_f: [0.5]
