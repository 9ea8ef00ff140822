tolerance:
  sample: 500
