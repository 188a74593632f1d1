# The default scenario's first 30 s (3001 steps): the recording test's `formation launch --record`.
sim:
  duration: 30.0
