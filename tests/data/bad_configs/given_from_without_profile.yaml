circular:
  given_from: results/seed_base/summary.json
