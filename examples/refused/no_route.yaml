# The default triangle needs passages 22.7 m wide (twice its footprint: 10 m of reach, robot.radius 0.3 m,
# robot.clearance 0.5 m, plus the route's 5% margin); the only gap in this wall is 12 m wide, so
# leader.path: auto refuses, naming the narrowest passage, its width and the obstacles that close the way.
leader:
  start: {x: 0.0, y: 0.0, heading_deg: 0.0}
  goal: {x: 120.0, y: 0.0, heading_deg: 0.0}
  path: auto
robot:
  clearance: 0.5
obstacles:
  - {polygon: [[58.0, -50.0], [62.0, -50.0], [62.0, -6.0], [58.0, -6.0]], name: wall_south}
  - {polygon: [[58.0, 6.0], [62.0, 6.0], [62.0, 50.0], [58.0, 50.0]], name: wall_north}
  - {circle: {x: 30.0, y: 25.0, radius: 4.0}, name: rock}
arena: {min: [-30.0, -40.0], max: [150.0, 40.0]}
