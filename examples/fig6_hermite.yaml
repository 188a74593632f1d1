# The paper's Fig. 6 headings (130° at the start, 80° at the goal), which its y(x) cubic folds into the
# wrong quadrant, planned with a parametric Hermite cubic instead.
leader:
  start: {x: 0.0, y: 0.0, heading_deg: 130.0}
  goal: {x: 100.0, y: 40.0, heading_deg: 80.0}
  path: hermite
  time_scaling: auto
formation:
  shape: triangle
  side: 4.0   # the loop's tightest radius is about 4 m: a 10 m triangle would need the inner follower to reverse
