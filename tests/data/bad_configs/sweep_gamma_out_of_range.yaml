study:
  sweeps: {gamma_deg: [10, 95]}
