# The default triangle crosses a field of rocks and walls with leader.path: auto: the planner finds the route
# (a visibility graph round the obstacles grown by the formation's footprint, searched by A*), turns its
# corners into quintic legs and checks every robot against every obstacle (docs/design.md, "Routes among
# obstacles"). No waypoint is given: plan.json's path lists the legs it made.
leader:
  start: {x: 0.0, y: 0.0, heading_deg: 0.0}
  goal: {x: 200.0, y: 0.0, heading_deg: 0.0}
  path: auto
  time_scaling: auto
robot:
  clearance: 0.5
obstacles:
  - {circle: {x: 35.0, y: 2.0, radius: 6.0}, name: rock_a}
  - {circle: {x: 60.0, y: 40.0, radius: 8.0}, name: rock_b}
  - {polygon: [[80.0, -60.0], [88.0, -60.0], [88.0, 12.0], [80.0, 12.0]], name: wall_a}
  - {circle: {x: 115.0, y: 20.0, radius: 5.0}, name: rock_c}
  - {polygon: [[135.0, -8.0], [150.0, -8.0], [150.0, 60.0], [143.0, 60.0], [143.0, 0.0], [135.0, 0.0]], name: wall_b}
  - {polygon: [[170.0, -40.0], [182.0, -30.0], [176.0, -18.0], [166.0, -26.0]], name: boulder}
arena: {min: [-30.0, -60.0], max: [230.0, 60.0]}
uwb:
  anchors: [[-30.0, -60.0, 3.0], [230.0, -60.0, 3.0], [230.0, 60.0, 3.0], [-30.0, 60.0, 3.0]]
