analysis:
  cs_profile: "fitted
