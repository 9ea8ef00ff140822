study:
  sweeps: {rho_a: [0.6]}
