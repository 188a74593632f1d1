# The CUHK-SZ planar installation simulated with range errors fitted to its real ranges by
#   scripts/uwb_fit_errors.py ranges.csv truth_body.csv
# (per-anchor bias, Gaussian core, exponential NLOS tail), three tags per robot, fused range by range
# with the biases estimated. A small triangle crosses the 7 x 6 m room at 0.25 m/s.
leader:
  start: {x: -2.0, y: -1.2, heading_deg: 20.0}
  goal: {x: 2.0, y: 1.2, heading_deg: 20.0}
  max_speed: 0.25
  max_accel: 0.2
formation:
  shape: triangle
  side: 1.0
robot:
  wheel_base: 0.3
  radius: 0.15
  min_separation: 0.4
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
  tags:
    - [-0.0689, -0.1423, 0.9745]
    - [-0.0750, 0.1402, 0.9750]
    - [0.2034, 0.1451, 0.9726]
  rate: 100
  anchor_bias: [0.147, 0.113, 0.121, 0.129, 0.188, 0.205, 0.242, 0.268]
  range_noise_std: 0.079
  outlier_probability: 0.0051
  outlier_distribution: exponential
  outlier_magnitude: 0.077
  estimate_bias: true
  bias_walk_std: 0.01
ekf:
  update: ranges
