face:
  width: 8.0
  sections: 1
