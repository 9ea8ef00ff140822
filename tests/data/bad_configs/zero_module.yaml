gear:
  module: 0
