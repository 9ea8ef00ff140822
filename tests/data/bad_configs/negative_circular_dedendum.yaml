circular:
  dedendum: -0.8
