analysis:
  pose_samples: 10
