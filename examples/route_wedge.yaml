# A route through waypoints (headings chosen where absent), with a wedge of 8 followers.
leader:
  start: {x: 0.0, y: 0.0, heading_deg: 0.0}
  waypoints:
    - {x: 60.0, y: 10.0}
    - {x: 110.0, y: 50.0, heading_deg: 90.0}
    - {x: 70.0, y: 90.0}
  goal: {x: 0.0, y: 80.0, heading_deg: 180.0}
  path: quintic
  time_scaling: auto
formation:
  shape: wedge
  count: 8
  spacing: 4.0
uwb:
  anchors: [[-30.0, -30.0, 3.0], [150.0, -30.0, 3.0], [150.0, 120.0, 3.0], [-30.0, 120.0, 3.0]]
