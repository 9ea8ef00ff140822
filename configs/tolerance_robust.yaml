# A robust Pareto optimisation of the seed's design under the tolerance model of seed_tolerance.yaml
# (studies/04_tolerances.py runs it with a small budget; as a file of its own:
#   hdopt optimise configs/tolerance_robust.yaml --out results/tolerance_robust).
# The robust metrics metric@pN are the N-th percentile of the metric under the tolerance model by
# first-order propagation (MODEL.md §11): metric + z_N sigma_lin, exact derivatives, each candidate's own
# fitted circular spline held fixed (only circular.flank_offset_um moves it).
gear: {module: 0.32, z_flexspline: 160, z_circular: 162, w0_coefficient: 1.0}
flexspline: {rho_a: 0.62, rho_f: 0.62, gamma_deg: 11.8}
analysis: {cs_profile: fitted}

optimise:
  variables: {rho_a: [0.45, 0.85], rho_f: [0.45, 0.85], gamma_deg: [7, 16]}   # mm, mm, deg (seed_pareto.yaml's)
  # seed_pareto.yaml's objectives (MODEL.md §8), the margin at its 5th percentile
  objectives: [backlash_working_mean_um, backlash_cv, interference_margin_um@p5, teeth_in_contact]
  # no interference outside the designed contact in 95 % of the manufactured gears (first order), and no
  # weaker root than the seed's tooth (seed_pareto.yaml's)
  constraints: {interference_margin_um@p5: 0.0, root_stress_index: 2.06}
  algorithm: nsga2
  pop_size: 40
  generations: 25
  seed: 1
  parallel: {backend: serial}
  refine: {points: 0}          # a percentile has no exact gradient: no refinement
  select: {weights: [0.4, 0.2, 0.2, 0.2]}

# the tolerance model of configs/seed_tolerance.yaml (the notebook checks that the two are the same)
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
