circular:
  addendum: 0.6
  rim: 1.6
