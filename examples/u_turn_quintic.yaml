# A U-turn: the goal lies beside the start, heading the other way. The quintic path has zero curvature
# at both ends, so the wheel speeds start and stop without a jump; time scaling keeps the outer
# follower's wheels within their limit in the turn.
leader:
  start: {x: 0.0, y: 0.0, heading_deg: 0.0}
  goal: {x: 0.0, y: 60.0, heading_deg: 180.0}
  path: quintic
  time_scaling: auto
formation:
  shape: triangle
  side: 6.0
uwb:
  anchors: [[-30.0, -30.0, 3.0], [90.0, -30.0, 3.0], [90.0, 90.0, 3.0], [-30.0, 90.0, 3.0]]
