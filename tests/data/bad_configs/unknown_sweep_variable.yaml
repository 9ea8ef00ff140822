study:
  sweeps: {module: [0.3, 0.4]}
