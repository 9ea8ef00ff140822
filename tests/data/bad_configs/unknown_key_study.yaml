study:
  sweep: {rho_a: [0.5, 0.6]}
