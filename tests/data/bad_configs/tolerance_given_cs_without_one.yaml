tolerance:
  cs: given
  parameters:
    rho_a: {sd: 0.002}
