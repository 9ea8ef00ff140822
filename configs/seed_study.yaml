# The seed paper's parametric study: each flexspline parameter swept alone around the base design
# (m 0.32 mm, Zf 160, Zc 162, w0* 1.0, rho_a = rho_f = 0.62 mm, gamma = 11.8 deg).
#   hdopt study configs/seed_study.yaml --out results/seed_study
gear: {module: 0.32, z_flexspline: 160, z_circular: 162, w0_coefficient: 1.0}
flexspline: {rho_a: 0.62, rho_f: 0.62, gamma_deg: 11.8}
analysis: {cs_profile: fitted}
study:
  base: {rho_a: 0.62, rho_f: 0.62, gamma_deg: 11.8}
  sweeps:
    rho_a: [0.40, 0.50, 0.60, 0.70, 0.80, 0.90]
    rho_f: [0.40, 0.50, 0.60, 0.70, 0.80, 0.90]
    gamma_deg: [6, 8, 10, 12, 14, 16, 18]
