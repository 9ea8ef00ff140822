circular:
  profile: given
  given:
    concave: {radius: 0.62, centre: [-0.366]}
    convex: {radius: 0.62, centre: [0.868, 25.999]}
