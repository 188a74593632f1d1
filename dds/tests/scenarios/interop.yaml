# The cross-vendor tests (test_dds_interop): the first 4 s of short.yaml, 400 steps.
leader:
  start: {x: 10.0, y: 10.0, heading_deg: 0.0}
  goal: {x: 60.0, y: 14.0, heading_deg: 10.0}
sim:
  duration: 4.0
