#pragma once
// A plan's references as tables, one row per plan sample: what a test compares the library against. The
// library itself never holds them (a plan is evaluated on demand); a test's plans are small enough to.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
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

/// The larger of a state's two wheel speeds, in magnitude (m/s).
[[nodiscard]] inline double largest_wheel_speed(const ReferenceState& s) {
  return std::max(std::abs(s.v_left), std::abs(s.v_right));
}

/// A brute-force scan of a robot's wheel speeds: the first sample above a threshold, and the largest.
struct WheelSpeedScan {
  double first_time = -1.0;  ///< s; negative when no sample is above the threshold
  double first_value = 0.0;  ///< m/s at first_time
  double worst = 0.0;        ///< m/s: the largest of all samples
  double worst_time = 0.0;   ///< s: the first sample at `worst`
};

[[nodiscard]] inline WheelSpeedScan scan_wheel_speeds(const std::vector<ReferenceState>& states, double threshold) {
  WheelSpeedScan scan;
  for (const ReferenceState& s : states) {
    const double wheel = largest_wheel_speed(s);
    if (wheel > threshold && scan.first_time < 0.0) {
      scan.first_time = s.t;
      scan.first_value = wheel;
    }
    if (wheel > scan.worst) {
      scan.worst = wheel;
      scan.worst_time = s.t;
    }
  }
  return scan;
}

}  // namespace formation
