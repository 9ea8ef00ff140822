# The seed's base design (configs/seed_base.yaml: m 0.32 mm, Zf 160, Zc 162, w0* 1.0, rho_a = rho_f =
# 0.62 mm, gamma = 11.8 deg) on a cup flexspline's face (MODEL.md §12): 5 sections over 8 mm, the design
# section (where w0 holds) in the middle, the diaphragm 35 mm from it; every section meshes with the design
# section's fitted CS.
gear:
  module: 0.32
  z_flexspline: 160
  z_circular: 162
  w0_coefficient: 1.0

flexspline:
  rho_a: 0.62
  rho_f: 0.62
  gamma_deg: 11.8

analysis:
  cs_profile: fitted

face:
  width: 8.0                # mm
  sections: 5               # evenly spaced, both edges included: z = -4, -2, 0, 2, 4 mm
  design_section: 4.0       # mm from the diaphragm-side edge (default width / 2)
  diaphragm_distance: 35.0  # L, mm from the diaphragm to the design section (null: no coning)
  taper_um_per_mm: 0.0      # kappa: section z's FS tooth moved by -kappa z along its axis
