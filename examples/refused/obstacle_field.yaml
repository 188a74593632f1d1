# The obstacle field of examples/obstacle_field.yaml with one more rock, on the left follower's way: the plan is
# refused, naming the robot, the rock, the time and the distance (--allow-infeasible plans it anyway).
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
  - {circle: {x: 43.0, y: 17.0, radius: 1.0}, name: stray}
  - {polygon: [[74.0, 8.0], [90.0, 8.0], [90.0, 20.0], [86.0, 20.0], [86.0, 12.0], [74.0, 12.0]], name: wall}
  - {polygon: [[100.0, -20.0], [108.0, -14.0], [104.0, -8.0], [98.0, -12.0]], name: boulder}
arena: {min: [-20.0, -30.0], max: [135.0, 35.0]}
uwb:
  anchors: [[-20.0, -30.0, 3.0], [135.0, -30.0, 3.0], [135.0, 35.0, 3.0], [-20.0, 35.0, 3.0]]
