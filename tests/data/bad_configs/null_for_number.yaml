gear:
  module:
