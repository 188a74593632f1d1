# A closed route (the goal is the start) driven by 20 followers in a 5-column grid behind the leader.
leader:
  start: {x: 0.0, y: 0.0, heading_deg: 0.0}
  waypoints:
    - {x: 70.0, y: 10.0}
    - {x: 80.0, y: 60.0}
    - {x: 10.0, y: 70.0}
    - {x: -15.0, y: 25.0}
  goal: {x: 0.0, y: 0.0, heading_deg: 0.0}
  path: quintic
  time_scaling: auto
formation:
  shape: grid
  count: 20
  columns: 5
  spacing: 3.0
uwb:
  anchors: [[-40.0, -40.0, 3.0], [130.0, -40.0, 3.0], [130.0, 120.0, 3.0], [-40.0, 120.0, 3.0]]
