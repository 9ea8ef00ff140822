face:
  width: 8.0
  sections: 4.5
