analysis:
  contact_tolerance_um: -1
