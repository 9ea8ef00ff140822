study:
  sweeps: {rho_a: [0.5, .nan, 0.7]}
