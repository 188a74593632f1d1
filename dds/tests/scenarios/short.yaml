# A short, gently curving run for the multi-process tests (kill, restart, flood, launch): about 55 s
# of plan and 75 s simulated, in the default scenario's UWB area with the default triangle formation.
leader:
  start: {x: 10.0, y: 10.0, heading_deg: 0.0}
  goal: {x: 60.0, y: 14.0, heading_deg: 10.0}
sim:
  duration: 75.0
