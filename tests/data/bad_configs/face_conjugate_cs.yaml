analysis:
  cs_profile: conjugate
face:
  width: 8.0
  sections: 5
  diaphragm_distance: 35.0
