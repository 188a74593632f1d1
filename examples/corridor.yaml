# The default triangle (10 m wide) through a corridor 6 m wide between two long walls: with reshape: auto
# the planner turns the formation into a column (formation.narrow's default) before the corridor and back
# into the triangle after it. The route's waypoint, in the corridor's middle, is given by hand.
leader:
  start: {x: 0.0, y: 0.0, heading_deg: 0.0}
  waypoints:
    - {x: 57.5, y: 0.0, heading_deg: 0.0}
  goal: {x: 125.0, y: 0.0, heading_deg: 0.0}
  path: hermite
robot:
  clearance: 0.3
formation:
  reshape: auto
  transition_time: 10.0
obstacles:
  - {polygon: [[40.0, 3.0], [75.0, 3.0], [75.0, 12.0], [40.0, 12.0]], name: north_wall}
  - {polygon: [[40.0, -12.0], [75.0, -12.0], [75.0, -3.0], [40.0, -3.0]], name: south_wall}
arena: {min: [-20.0, -25.0], max: [135.0, 25.0]}
uwb:
  anchors: [[-20.0, -25.0, 3.0], [135.0, -25.0, 3.0], [135.0, 25.0, 3.0], [-20.0, 25.0, 3.0]]
