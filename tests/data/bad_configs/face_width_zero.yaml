face:
  width: 0
  sections: 5
