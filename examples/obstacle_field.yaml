# The default triangle through a field of rocks and a wall, inside a fenced arena: the route's waypoints
# are chosen by hand between the obstacles, and the plan checks every robot against every obstacle.
leader:
  start: {x: 0.0, y: 0.0, heading_deg: 0.0}
  waypoints:
    - {x: 40.0, y: 12.0}
    - {x: 80.0, y: -6.0}
  goal: {x: 120.0, y: 6.0, heading_deg: 0.0}
  path: hermite
robot:
  clearance: 0.5
obstacles:
  - {circle: {x: 22.0, y: -8.0, radius: 3.0}, name: rock_a}
  - {circle: {x: 45.0, y: 25.0, radius: 4.0}, name: rock_b}
  - {circle: {x: 62.0, y: -12.0, radius: 2.5}, name: rock_c}
  - {polygon: [[74.0, 8.0], [90.0, 8.0], [90.0, 20.0], [86.0, 20.0], [86.0, 12.0], [74.0, 12.0]], name: wall}
  - {polygon: [[100.0, -20.0], [108.0, -14.0], [104.0, -8.0], [98.0, -12.0]], name: boulder}
arena: {min: [-20.0, -30.0], max: [135.0, 35.0]}
uwb:
  anchors: [[-20.0, -30.0, 3.0], [135.0, -30.0, 3.0], [135.0, 35.0, 3.0], [-20.0, 35.0, 3.0]]
