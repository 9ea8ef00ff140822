# Liu et al., Machines 13 (2025) 535: the double circular arc given by its arc centres (MODEL.md §9),
# on a cosine wave generator with the small-deformation kinematics of the paper (eqs. 14, 21, 23).
# Expected: r_m = 24.275 mm, gamma = 0.2870367 rad, l1 = 0.2682503, l2 = 0.4008491, l3 = 0.7293356 mm.
gear:
  module: 0.5
  z_flexspline: 100
  z_circular: 102
  w0: 0.5                     # mm
  wave_generator: cosine
  kinematics: small_deformation

flexspline:
  construction: centres
  r1: 0.685                   # convex arc radius (= rho_a), mm
  c1: 0.332
  e1: 0.155
  r2: 0.785                   # concave arc radius (= rho_f), mm
  c2: 0.330
  e2: 0.134
  ha: 0.275                   # mm
  hf: 0.375                   # mm
  mu_s: 0.01                  # s = mu_s m Zf
  mu_t: 0.6                   # t = mu_t s

analysis:
  cs_profile: fitted
