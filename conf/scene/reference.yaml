# The reference scene: a table and 4 cameras around the focus point.
table:
  top_height: 1.0
  center: [0.5, 0.0]
  size: [1.0, 1.2, 0.05]
cameras:
  focus: [0.5, 0.0, 1.1]
  distance: 0.9
  pitch_deg: -25.0
  yaws_deg: [20.0, 160.0, 210.0, 330.0]
  width: 640
  height: 480
  fov_deg: 60.0
  near: 0.05
  far: 4.0
max_dist_from_mean: 0.2   # segmented points farther than this from their cloud's mean are dropped
physics:
  time_step: 0.004166666666666667
  gravity: -9.81
  solver_iterations: 50
