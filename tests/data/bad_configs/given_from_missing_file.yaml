circular:
  profile: given
  given_from: results/no_such_run/summary.json
