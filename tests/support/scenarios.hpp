#pragma once
// Scenarios that the tests of several layers start from, each short enough to plan and run quickly under
// the sanitizers.

#include <optional>

#include "formation/core/angles.hpp"
#include "formation/sim/scenario.hpp"

namespace formation::test_support {

/// The leader from `start` to `goal`, with `count` followers in `shape` at `spacing`.
inline Scenario leg(const Pose2& start, const Pose2& goal, FormationShape shape, int count, double spacing) {
  Scenario scenario;
  scenario.leader.start = start;
  scenario.leader.goal = goal;
  scenario.formation.shape = shape;
  scenario.formation.count = count;
  scenario.formation.spacing = spacing;
  return scenario;
}

/// The same from the origin, heading +x.
inline Scenario leg_to(const Pose2& goal, FormationShape shape, int count, double spacing) {
  return leg({0.0, 0.0, 0.0}, goal, shape, count, spacing);
}

/// `count` followers in a grid of `columns` at 3 m behind a leader driving to `goal` for `duration` s.
inline Scenario grid_to(const Pose2& goal, int count, int columns, double duration) {
  Scenario scenario = leg_to(goal, FormationShape::grid, count, 3.0);
  scenario.formation.columns = columns;
  scenario.sim.duration = duration;
  return scenario;
}

/// A Hermite path turning both ways, (0, 0) through (30, 15) to (60, 0) at −30°, sampled every `dt` s.
inline Scenario curvy(double dt) {
  Scenario scenario;
  scenario.leader.path = PathKind::hermite;
  scenario.leader.start = {0.0, 0.0, 0.0};
  scenario.leader.waypoints = {{30.0, 15.0, std::nullopt}};
  scenario.leader.goal = {60.0, 0.0, deg_to_rad(-30.0)};
  scenario.sim.dt = dt;
  return scenario;
}

/// `scenario` ranging as real hardware does: range by range, round robin at 50 Hz from two tags, every
/// anchor biased and the biases estimated on line, exponential NLOS outliers of 0.3 m.
inline Scenario with_real_ranging(Scenario s) {
  s.ekf.update = UwbUpdate::ranges;
  s.uwb.schedule = UwbSchedule::round_robin;
  s.uwb.rate = 50.0;
  s.uwb.tags = {{0.2, 0.1, 0.3}, {-0.2, -0.1, 0.3}};
  s.uwb.estimate_bias = true;
  s.uwb.anchor_bias = {0.1, 0.2, 0.15, 0.05};
  s.uwb.outlier_distribution = OutlierDistribution::exponential;
  s.uwb.outlier_magnitude = 0.3;
  return s;
}

}  // namespace formation::test_support
