# Pareto optimisation around the seed's base design (m 0.32 mm, Zf 160, Zc 162, w0* 1.0;
# rho_a = rho_f = 0.62 mm, gamma = 11.8 deg sits inside the bounds below).
#   hdopt optimise configs/seed_pareto.yaml --out results/seed_pareto       (--resume continues a killed run)
gear: {module: 0.32, z_flexspline: 160, z_circular: 162, w0_coefficient: 1.0}
flexspline: {rho_a: 0.62, rho_f: 0.62, gamma_deg: 11.8}
analysis: {cs_profile: fitted}

optimise:
  # the box: every design in it is a valid tooth (4,000 random ones checked). The root constraint below,
  # not the box, keeps ρf off its lower bound. A sharper tip than ρa 0.45 mm is valid too, and about a
  # quarter of the front leans on that bound (the run's diagnostics say so): nothing in the model weighs
  # the tip's contact stress or wear, so the box stands for it here - widen it knowingly
  variables: {rho_a: [0.45, 0.85], rho_f: [0.45, 0.85], gamma_deg: [7, 16]}   # mm, mm, deg
  objectives:                  # MODEL.md §8: four that trade (pairwise |Spearman| < 0.9 on the front)
    - backlash_working_mean_um # min: the play a user feels, pairs within analysis.working_zone_deg (20°)
    - backlash_cv              # min: uniformity, std/mean (the std alone only repeats the mean)
    - interference_margin_um   # max: the clearance the tooth keeps outside its designed contact
    - teeth_in_contact         # max: load sharing, 2·Zf·contact_poses/360 (the flank length hardly moves)
  constraints:
    interference_margin_um: 0.0   # >= 0: no interference outside the designed contact (MODEL.md §7)
    root_stress_index: 2.06       # <= the seed's tooth (2.0555): no weaker root, what keeps ρf up (§7a)
  algorithm: nsga2            # nsga2 | nsga3 | agemoea (pymoo)
  pop_size: 100
  generations: 100            # the initial population included: 10,000 evaluations
  seed: 1
  parallel: {backend: serial} # serial | processes | dask (+ workers, scheduler_address, batch_size, retries)
  refine: {points: 0}         # > 0: gradient refinement of that many front points (hdopt.refine; + max_iter)
  select: {weights: [0.4, 0.2, 0.2, 0.2]}   # ASF choice; a larger weight, a more important objective (the play)
