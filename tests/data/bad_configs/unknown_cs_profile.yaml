analysis:
  cs_profile: best
