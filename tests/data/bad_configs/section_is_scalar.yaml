flexspline: 0.62
