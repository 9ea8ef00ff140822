gear:
  module: 1.0e6
