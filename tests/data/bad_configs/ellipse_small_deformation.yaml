gear:
  wave_generator: ellipse
  kinematics: small_deformation
