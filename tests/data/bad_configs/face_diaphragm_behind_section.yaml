face:
  width: 8.0
  sections: 5
  design_section: 4.0
  diaphragm_distance: 3.0
