# the seed's fitted CS moved 1 mm outwards: it does not cross the CS band
circular:
  profile: given
  given:
    concave: {radius: 0.6204, centre: [-0.3658, 26.8389]}
    convex: {radius: 0.6196, centre: [0.8675, 26.9991]}
