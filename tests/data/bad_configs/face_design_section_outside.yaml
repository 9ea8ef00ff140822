face:
  width: 8.0
  sections: 5
  design_section: 9.0
