# All three tags of the CUHK-SZ planar UWB data set (scripts/uwb_cuhk_convert.py), replayed by
#   formation localize examples/uwb-cuhk/three_tags.yaml --ranges ranges.csv --truth truth_body.csv
# No odometry: the position walks (ekf.position_walk_std); the body centre is the tracked point,
# the heading is found from the tags' lever arms.
leader:
  start: {x: 0.0, y: 0.0, heading_deg: 0.0}
uwb:
  anchors:
    - [-3.4203, 3.0053, 1.0442]
    - [0.0016, 3.0110, 1.0446]
    - [3.6056, 2.9795, 1.0463]
    - [3.6011, -0.0008, 1.0422]
    - [3.5674, -3.0087, 1.0443]
    - [-0.0072, -2.9652, 1.0444]
    - [-3.4673, -2.9587, 1.0445]
    - [-3.4858, -0.0098, 1.0457]
  tag_height: 0.9745
  tags:
    - [-0.0689, -0.1423, 0.9745]
    - [-0.0750, 0.1402, 0.9750]
    - [0.2034, 0.1451, 0.9726]
  range_noise_std: 0.12
  estimate_bias: true
  bias_prior_std: 0.3
  bias_walk_std: 0.01
ekf:
  update: ranges
  initial_position_std: 10.0
  initial_heading_std: 3.0
  speed_noise_std: 0.0
  yaw_rate_noise_std: 0.0
  position_walk_std: 0.3
  heading_walk_std: 0.2
  huber_k: 1.345
  range_gate: 10.827566170662733
  reinit_after: 5
