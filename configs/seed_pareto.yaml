# Pareto optimisation around the seed's base design (m 0.32 mm, Zf 160, Zc 162, w0* 1.0;
# rho_a = rho_f = 0.62 mm, gamma = 11.8 deg sits inside the bounds below).
#   hdopt optimise configs/seed_pareto.yaml --out results/seed_pareto       (--resume continues a killed run)
gear: {module: 0.32, z_flexspline: 160, z_circular: 162, w0_coefficient: 1.0}
flexspline: {rho_a: 0.62, rho_f: 0.62, gamma_deg: 11.8}
analysis: {cs_profile: fitted}

optimise:
  variables: {rho_a: [0.45, 0.85], rho_f: [0.45, 0.85], gamma_deg: [7, 16]}   # mm, mm, deg
  objectives: [backlash_mean_um, backlash_std_um, interference_margin_um, conjugate_length_mm]  # MODEL.md §8
  # metric >= value for "max" metrics (<= for "min"): no interference outside the designed contact
  # (MODEL.md §7, §8: the margin is the least gap beyond the contact basin's walls)
  constraints: {interference_margin_um: 0.0}
  algorithm: nsga2            # nsga2 | nsga3 | agemoea (pymoo)
  pop_size: 100
  generations: 100            # the initial population included: 10,000 evaluations
  seed: 1
  parallel: {backend: serial} # serial | processes | dask (+ workers, scheduler_address, batch_size, retries)
  refine: {points: 0}         # > 0: gradient refinement of that many front points (hdopt.refine; + max_iter)
  select: {weights: [0.4, 0.2, 0.2, 0.2]}   # ASF choice; a larger weight, a more important objective
