circular:
  profile: given
  given:
    concave: {radius: 0.9, centre: [-0.3658, 25.8389]}
    convex: {radius: 0.9, centre: [0.8675, 25.9991]}
