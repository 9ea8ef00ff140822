gear:
  wave_generator: cam
