gear:
  module: .inf
