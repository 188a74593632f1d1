#pragma once
// A plan's references as tables, one row per plan sample: what a test compares the library against. The
// library itself never holds them (a plan is evaluated on demand); a test's plans are small enough to.

#include <Eigen/Core>
#include <vector>

#include "formation/planning/follower.hpp"
#include "formation/planning/plan.hpp"

namespace formation {

struct SampledRobot {
  std::vector<ReferenceState> states;  ///< reference_at at every plan time
  std::vector<PaperVelocity> paper;    ///< eq 10–14 (leader) or paper_follower_velocities of the states (followers)
};

/// Every robot's states and paper velocities, each robot evaluated on its own with reference_at (not the
/// PlanSampler the library samples with), the followers' paper velocities by the table-wide
/// paper_follower_velocities.
[[nodiscard]] inline std::vector<SampledRobot> sample_plan(const Plan& plan) {
  std::vector<double> times(plan.times.size());
  for (std::size_t k = 0; k < times.size(); ++k) times[k] = plan.times[k];
  std::vector<SampledRobot> robots(plan.robots.size());
  for (std::size_t r = 0; r < robots.size(); ++r) {
    std::vector<Eigen::Vector2d> positions;
    for (const double t : times) {
      robots[r].states.push_back(reference_at(plan, r, t));
      positions.emplace_back(robots[r].states.back().x, robots[r].states.back().y);
    }
    if (r == 0) {
      for (const double t : times) robots[r].paper.push_back(plan.leader.paper_at(t));
    } else {
      robots[r].paper = paper_follower_velocities(positions, times, plan.params.robot.wheel_base);
    }
  }
  return robots;
}

}  // namespace formation
