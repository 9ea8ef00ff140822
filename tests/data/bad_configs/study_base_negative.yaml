study:
  base: {rho_a: -0.62, rho_f: 0.62, gamma_deg: 11.8}
  sweeps: {rho_a: [0.5, 0.6]}
