# The seed paper's base design (MODEL.md §1): m 0.32 mm, Zf 160, Zc 162, w0* 1.0,
# rho_a = rho_f = 0.62 mm, gamma = 11.8 deg. Every key shown with its default.
gear:
  module: 0.32            # mm
  z_flexspline: 160
  z_circular: 162
  w0_coefficient: 1.0     # w0 = w0* m (Zc - Zf) / 2

flexspline:
  addendum: 0.6           # tip circle r_f + ha* m
  dedendum: 0.8           # root circle r_f - hf* m
  thickness_ratio: 0.5    # arc tooth thickness on the pitch circle / (pi m)
  tangent_above: 0.15     # common tangent above the pitch point, modules
  tangent_below: 0.15     # common tangent below the pitch point, modules
  rim: 1.6                # rim thickness under the root, modules
  rho_a: 0.62             # convex (tip) arc radius, mm
  rho_f: 0.62             # concave (root) arc radius, mm
  gamma_deg: 11.8         # common tangent inclination to the tooth axis

circular:
  addendum: 0.6           # CS tip circle r_c - ha_c* m
  dedendum: 0.8           # CS root circle r_c + hf_c* m

analysis:
  cs_profile: fitted      # profile the backlash objectives use: conjugate | fitted | given
  contact_tolerance_um: 1.0  # a secondary contact this close to the conjugate CS carries load; a gap this
                             # far above the contact's is a wall of the contact basin (the margin lies beyond)
  pose_samples: 361       # poses over [-90, 90] deg that bracket the exact contact roots
  flank_samples: 161      # flank points u at which contacts are reported
  gap_flank_samples: 241  # FS flank samples for the gaps against the conjugate CS (the fitted CS: exact)
  gap_pose_samples: 121   # poses for the least gap and the margin (local minima and ends refined)
  plot_pose_deg: 0.0      # pose of the tooth-pair figure
