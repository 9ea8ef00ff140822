circular:
  profile: given
  given_from: results/base/summary.json
  given:
    concave: {radius: 0.62, centre: [-0.366, 25.839]}
    convex: {radius: 0.62, centre: [0.868, 25.999]}
