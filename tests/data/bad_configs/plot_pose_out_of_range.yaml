analysis:
  plot_pose_deg: 120
