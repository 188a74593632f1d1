// The replay of what a simulated robot measured (RunObserver::on_measurements) reproduces the robot's own
// estimates to the bit: `formation localize` runs the robots' localization, not a copy of it.
#include <gtest/gtest.h>

#include <map>
#include <optional>
#include <span>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/localization/replay.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/simulator.hpp"
#include "support/scenarios.hpp"

namespace formation {
namespace {

// The leader's measurements as a log, and its estimates.
class LeaderLog final : public RunObserver {
 public:
  void on_fix(std::size_t, const FixSample&) override {}
  void on_measurements(std::size_t robot, double t, const std::optional<WheelSpeeds>& odometry,
                       std::span<const RangeMeasurement> ranges) override {
    if (robot != 0) return;
    // The first row only starts the clock: a replay predicts from the second row on, as the robot does.
    odometry_.push_back({t, odometry ? odometry->left : 0.0, odometry ? odometry->right : 0.0});
    for (const RangeMeasurement& r : ranges) ranges_.push_back({t, r.anchor, r.tag, r.range_m});
  }
  void on_step(std::size_t, double t, const std::vector<RobotSample>& robots) override {
    estimates_[t] = robots[0].estimate;
  }

  std::vector<OdometrySample> odometry_;
  std::vector<TimedRange> ranges_;
  std::map<double, Pose2> estimates_;
};

void expect_replay_reproduces_the_run(const Scenario& s) {
  const Plan plan = plan_scenario(s);
  LeaderLog log;
  simulate(s, plan, log);
  ASSERT_FALSE(log.ranges_.empty());
  const Pose2 start = initial_poses(plan).at(0);
  const ReplayResult replay =
      replay_log(s.uwb, s.ekf, s.robot.wheel_base, {start.x, start.y, start.heading}, log.ranges_, log.odometry_);
  ASSERT_GT(replay.estimates.size(), log.estimates_.size() / 2);
  for (const EstimateRow& row : replay.estimates) {
    const Pose2& run = log.estimates_.at(row.t);
    ASSERT_EQ(row.x, run.x) << "t = " << row.t;
    ASSERT_EQ(row.y, run.y) << "t = " << row.t;
    ASSERT_EQ(row.heading, run.heading) << "t = " << row.t;
  }
}

Scenario short_run() {
  Scenario s;
  s.leader.goal = {30.0, 8.0, deg_to_rad(30.0)};
  s.sim.odometry_noise = 0.02;
  s.uwb.outlier_probability = 0.05;
  return s;
}

TEST(ReplayRun, ReproducesTheRobotsFixModeEstimatesExactly) { expect_replay_reproduces_the_run(short_run()); }

TEST(ReplayRun, ReproducesTheRobotsRangesModeEstimatesExactly) {
  expect_replay_reproduces_the_run(test_support::with_real_ranging(short_run()));
}

}  // namespace
}  // namespace formation
