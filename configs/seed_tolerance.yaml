# The seed's base design under manufacturing tolerances (MODEL.md §11):
#   hdopt tolerance configs/seed_tolerance.yaml --out results/seed_tolerance
# Each sample perturbs the flexspline and the wave generator and meshes it with the base design's fitted
# circular spline, held fixed (tolerance.cs: nominal); the CS moves only by its own flank offset.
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
