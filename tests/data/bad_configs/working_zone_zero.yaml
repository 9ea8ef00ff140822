analysis:
  working_zone_deg: 0
