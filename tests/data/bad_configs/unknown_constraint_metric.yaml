optimise:
  constraints: {stress_mpa: 100}
