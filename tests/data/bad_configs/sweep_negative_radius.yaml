study:
  sweeps: {rho_f: [-0.2, 0.6]}
