gearbox:
  module: 0.32
