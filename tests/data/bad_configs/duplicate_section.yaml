gear:
  module: 0.32
flexspline:
  rho_a: 0.62
gear:
  module: 0.40
