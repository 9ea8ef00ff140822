# latin-1 degree sign below
flexspline:
  gamma_deg: 11.8 °
