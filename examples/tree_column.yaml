# A tree: each robot follows the one in front of it, not the leader (Jinyan et al., cited by the paper).
leader:
  start: {x: 0.0, y: 0.0, heading_deg: 10.0}
  goal: {x: 100.0, y: 20.0, heading_deg: 10.0}
  path: hermite
formation:
  followers:
    - {name: second, x: -4.0, y: 0.0}
    - {name: third, x: -4.0, y: 0.0, leader: second}
    - {name: fourth, x: -4.0, y: 0.0, leader: third}
uwb:
  anchors: [[-20.0, -30.0, 3.0], [120.0, -30.0, 3.0], [120.0, 50.0, 3.0], [-20.0, 50.0, 3.0]]
