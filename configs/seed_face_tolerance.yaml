# The seed's tolerance model (configs/seed_tolerance.yaml) on the seed's cup face (configs/seed_face.yaml,
# MODEL.md §11 and §12): each sample meshed at every one of the 5 sections against the nominal design
# section's fitted CS; tolerance.json's face block gives the probabilities anywhere on the face.
gear: {module: 0.32, z_flexspline: 160, z_circular: 162, w0_coefficient: 1.0}
flexspline: {rho_a: 0.62, rho_f: 0.62, gamma_deg: 11.8, flank_offset_um: 0.0}
circular: {flank_offset_um: 0.0}
tolerance:
  samples: 2000
  seed: 1
  cs: nominal
  parameters:
    rho_a: {sd: 0.002}                      # mm
    rho_f: {sd: 0.002}                      # mm
    gamma_deg: {sd: 0.02}                   # deg
    gear.w0_coefficient: {sd: 0.01}         # 1 % of w0
    flexspline.flank_offset_um: {sd: 1.0}   # um, + thicker FS tooth
    circular.flank_offset_um: {sd: 1.0}     # um, + thinner CS tooth
face:
  width: 8.0                # mm
  sections: 5               # z = -4, -2, 0, 2, 4 mm
  design_section: 4.0       # mm from the diaphragm-side edge
  diaphragm_distance: 35.0  # L, mm
  taper_um_per_mm: 0.0
