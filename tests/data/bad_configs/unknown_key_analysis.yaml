analysis:
  pose_sample: 1801
