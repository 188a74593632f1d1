// What a plan answers about its robots (plan.hpp): names, the tree of parents, whether it can be driven;
// checked against a brute-force walk of the followers' specs. And the names a robot may not take.

#include <gtest/gtest.h>

#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "formation/core/enum_names.hpp"
#include "formation/planning/plan.hpp"
#include "formation/planning/plan_work.hpp"
#include "support/expect_parameter_error.hpp"

namespace formation {
namespace {

// leader ← a ← {b, c}, c ← d: depths 0, 1, 2, 2, 3.
PlanningParams tree() {
  PlanningParams params;
  params.leader.path = PathKind::hermite;
  params.formation.shape = FormationShape::custom;
  params.formation.followers = {
      {"a", {-5.0, 0.0}, "leader"}, {"b", {-5.0, 3.0}, "a"}, {"c", {-5.0, -3.0}, "a"}, {"d", {-5.0, 0.0}, "c"}};
  return params;
}

TEST(PlanQueries, TreeAnsweredAsTheSpecsSay) {
  const PlanningParams params = tree();
  const Plan plan = make_plan(params);
  ASSERT_EQ(plan.robots.size(), 5u);
  EXPECT_FALSE(plan.index_of("nobody").has_value());
  EXPECT_FALSE(plan.parent_of(0).has_value());
  EXPECT_FALSE(plan.parent_of(plan.robots.size()).has_value());
  for (const FollowerSpec& spec : params.formation.followers) {
    const std::optional<std::size_t> robot = plan.index_of(spec.name);
    ASSERT_TRUE(robot.has_value()) << spec.name;
    EXPECT_EQ(plan.robots[*robot].name, spec.name);
    EXPECT_EQ(plan.parent_of(*robot), plan.index_of(spec.parent)) << spec.name;
    // Depth by walking the specs' names, independently of the plan's order.
    std::size_t depth = 0;
    for (std::string at = spec.name; at != kLeaderName; ++depth) {
      for (const FollowerSpec& other : params.formation.followers) {
        if (other.name == at) {
          at = other.parent;
          break;
        }
      }
    }
    EXPECT_EQ(plan.depth_of(*robot), depth) << spec.name;
  }
  EXPECT_EQ(plan.depth_of(0), 0u);
  for (std::size_t r = 0; r < plan.robots.size(); ++r) {
    std::set<std::string> expected;
    for (const FollowerSpec& spec : params.formation.followers) {
      if (spec.parent == plan.robots[r].name) expected.insert(spec.name);
    }
    std::set<std::string> children;
    for (const std::size_t child : plan.children_of(r)) {
      EXPECT_GT(child, r) << "a child comes after its parent in plan order";
      children.insert(plan.robots[child].name);
    }
    EXPECT_EQ(children, expected) << plan.robots[r].name;
  }
}

TEST(PlanQueries, DrivableMeansNoRefusal) {
  PlanningParams params;
  const Plan fine = make_plan(params);
  EXPECT_TRUE(fine.is_drivable());
  EXPECT_TRUE(fine.refusals().empty());
  // Every robot within its wheel limits, but closer to each other than the minimum separation allows.
  params.robot.min_separation = 2.0 * params.formation.side;
  const Plan crowded = make_plan(params);
  for (const RobotPlan& robot : crowded.robots) EXPECT_TRUE(robot.feasible()) << robot.name;
  EXPECT_FALSE(crowded.is_drivable());
  ASSERT_EQ(crowded.refusals().size(), 1u);
  EXPECT_NE(crowded.refusals().front().find("robot.min_separation"), std::string::npos);
  EXPECT_NO_THROW(require_drivable(crowded, true));
  EXPECT_THROW(require_drivable(crowded, false), std::runtime_error);
}

TEST(PlanQueries, ReservedNamesAreRefused) {
  for (const std::string_view reserved : {kLeaderName, kWorldProcessName}) {
    PlanningParams params = tree();
    params.formation.followers[1].name = std::string(reserved);
    test_support::expect_parameter_error([&] { static_cast<void>(make_plan(params)); }, "formation.followers[1].name",
                                         "\"" + std::string(reserved) + "\"", "is the name of");
  }
}

TEST(TimeGrid, EqualsTheListOfSampleTimes) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> duration(0.0, 500.0);
  std::uniform_real_distribution<double> step(1e-3, 0.5);
  for (int trial = 0; trial < 200; ++trial) {
    const double d = trial == 0 ? 0.0 : duration(rng);
    const double dt = trial == 1 ? 0.1 : step(rng);
    const TimeGrid grid(d, dt);
    const std::vector<double> times = sample_times(d, dt);
    ASSERT_EQ(grid.size(), times.size()) << d << " " << dt;
    for (std::size_t k = 0; k < times.size(); ++k) ASSERT_EQ(grid[k], times[k]) << k;
    EXPECT_EQ(grid.back(), d);
  }
  test_support::expect_parameter_error([] { static_cast<void>(TimeGrid(-1.0, 0.1)); }, "duration", "-1", "at least 0");
}

TEST(PlanQueries, ProgressCountsTheWorkUnitsOfEveryPass) {
  for (const TimeScaling scaling : {TimeScaling::none, TimeScaling::automatic}) {
    PlanningParams params = tree();
    params.leader.time_scaling = scaling;
    params.robot.max_wheel_speed = 1.05;  // the tree's outer followers break it: time scaling has work to do
    std::vector<double> fractions;
    double counted = 0.0;
    const Plan plan = make_plan(params, [&](double fraction, double units) {
      fractions.push_back(fraction);
      counted = units;
    });
    ASSERT_FALSE(fractions.empty());
    EXPECT_EQ(fractions.back(), 1.0);
    for (const double fraction : fractions) {
      EXPECT_TRUE(fraction >= 0.0 && fraction <= 1.0) << fraction;
    }
    // One pass, and one more per time scaling iteration, each over every sample of every robot and the
    // tree's frames (at most the model's); each re-plan is slower than the one before, so the last has
    // the most samples.
    const bool scaled = scaling == TimeScaling::automatic;
    const double last = plan_pass_units(static_cast<double>(plan.times.size()), plan.robots.size(),
                                        tree_frames_per_sample(plan.followers), scaled);
    const double passes = 1.0 + plan.time_scaling.iterations;
    const double robot_samples = static_cast<double>(plan.times.size() * plan.robots.size());
    EXPECT_GE(counted, robot_samples * (scaled ? kScalingPassUnits : 1.0));
    EXPECT_LE(counted, passes * last);
    EXPECT_EQ(plan.time_scaling.applied, scaled);
  }
}

TEST(EnumNames, EveryTableNamesEachValueOnce) {
  const auto check = [](const auto& table) {
    std::set<std::string_view> names;
    std::set<int> values;
    for (const auto& entry : table) {
      EXPECT_TRUE(names.insert(entry.name).second) << entry.name;
      EXPECT_TRUE(values.insert(static_cast<int>(entry.value)).second) << entry.name;
      EXPECT_EQ(to_string(entry.value), entry.name);
    }
  };
  check(kPathKindNames);
  check(kTimeScalingNames);
  check(kFormationShapeNames);
  EXPECT_EQ(std::size(kFormationShapeNames), static_cast<std::size_t>(FormationShape::custom) + 1);
  EXPECT_EQ(std::size(kPathKindNames), static_cast<std::size_t>(PathKind::automatic) + 1);
}

}  // namespace
}  // namespace formation
