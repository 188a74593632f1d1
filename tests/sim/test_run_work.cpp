// The run's cost model (run_summary.hpp: run_pairs, kPairCheckUnits) against independent counts, and the
// refusals require_runnable makes from it before a run, never by a clock.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "formation/core/proximity.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/scenario.hpp"
#include "support/scenarios.hpp"

namespace formation {
namespace {

std::size_t brute_force_pairs(const std::vector<Eigen::Vector2d>& points, double radius) {
  std::size_t count = 0;
  for (std::size_t a = 0; a < points.size(); ++a) {
    for (std::size_t b = a + 1; b < points.size(); ++b) {
      count += std::hypot(points[a].x() - points[b].x(), points[a].y() - points[b].y()) <= radius ? 1 : 0;
    }
  }
  return count;
}

TEST(RunWork, CountPairsWithinCountsWhatAPairByPairScanCountsAndStops) {
  std::mt19937 random(5);
  for (int trial = 0; trial < 20; ++trial) {
    std::uniform_real_distribution<double> coordinate(-20.0, 20.0);
    std::vector<Eigen::Vector2d> points(50 + 10 * static_cast<std::size_t>(trial));
    for (Eigen::Vector2d& p : points) p = {coordinate(random), coordinate(random)};
    points[3] = points[7];  // on top of each other
    const double radius = 0.5 + trial;
    const std::size_t expected = brute_force_pairs(points, radius);
    EXPECT_EQ(count_pairs_within(points, radius), expected) << trial;
    EXPECT_EQ(count_pairs_within(points, radius, expected / 2), expected / 2) << trial;
    EXPECT_EQ(count_pairs_within(points, radius), pairs_within(points, radius).size()) << trial;
  }
}

Scenario overlapping_grid(double radius) {
  Scenario scenario = test_support::grid_to({0.01, 0.0, 0.0}, 120, 11, 1.0);
  scenario.robot.radius = radius;
  return scenario;
}

TEST(RunWork, RunPairsAreTheNeighbourListsCandidatesAtTheStart) {
  for (const double radius : {0.3, 2.0, 10.0}) {
    const Scenario scenario = overlapping_grid(radius);
    const Plan plan = plan_scenario(scenario);
    std::vector<Eigen::Vector2d> start;
    for (const Pose2& pose : initial_poses(plan)) start.emplace_back(pose.x, pose.y);
    const double limit = std::max(scenario.robot.min_separation, 2.0 * radius) + kProximityMargin;
    const RunPairs pairs = run_pairs(scenario, plan);
    EXPECT_EQ(pairs.proximity, brute_force_pairs(start, limit)) << radius;
    EXPECT_GE(pairs.formation, formation_pairs(plan).size()) << radius;
  }
}

TEST(RunWork, TheWorstAcceptedRunIsWithinItsBudgetAndOneUnitLessIsRefused) {
  const Scenario scenario = overlapping_grid(10.0);
  const Plan plan = plan_scenario(scenario);
  const double steps = std::floor(run_duration(scenario, plan) / scenario.sim.dt) + 2.0;
  const RunPairs pairs = run_pairs(scenario, plan);
  const double units = steps * static_cast<double>(plan.robots.size()) +
                       steps * kPairCheckUnits * static_cast<double>(pairs.proximity + pairs.formation);
  EXPECT_NO_THROW(require_runnable(scenario, plan, units));
  try {
    require_runnable(scenario, plan, units - 1.0);
    ADD_FAILURE() << "accepted over the budget";
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), "robot.radius");
    const std::string message = error.what();
    EXPECT_NE(message.find(std::to_string(pairs.proximity) + " pairs within 2 × robot.radius = 20 m (+ 0.5 m)"),
              std::string::npos)
        << message;
    EXPECT_NE(message.find("limit " + format_value(units - 1.0) + ", raise it with --max-samples"), std::string::npos)
        << message;
  }
}

TEST(RunWork, MoreThanAMillionPairsAreRefusedWhateverTheBudget) {
  Scenario scenario = overlapping_grid(100.0);
  scenario.formation.count = 1500;
  scenario.formation.columns = 39;
  const Plan plan = plan_scenario(scenario);
  try {
    require_runnable(scenario, plan, 1e12);
    ADD_FAILURE() << "accepted";
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), "robot.radius");
    EXPECT_NE(std::string(error.what()).find("1000001 pairs within 2 × robot.radius = 200 m"), std::string::npos)
        << error.what();
    EXPECT_NE(std::string(error.what()).find("at most 1000000 pairs in any case"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace formation
