// The planner's cost model (plan_work.hpp) against the work the planner does, counted by its own
// instruments (PlanSampler::frames, the progress callback's work units), never by a clock.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "formation/planning/plan.hpp"
#include "formation/planning/plan_work.hpp"
#include "support/expect_parameter_error.hpp"
#include "support/random_trees.hpp"

namespace formation {
namespace {

using test_support::random_tree;

// Deeper than any test of the frames' values needs: the work does not depend on them.
constexpr std::size_t kTreeDepth = 6;

// The frames each robot's stencil needs, walked up from each follower independently of the model's pass:
// three (s, s ± h) for a follower with followers, four more ((s ± h) ± h) for a follower of the leader with
// followers two levels down; the leader's path at 3 or 7 arc lengths once a follower of the leader needs its
// frame at s ± h, or also at (s ± h) ± h, each kLeaderFrameWeight.
std::size_t stencil_frames(const std::vector<FollowerSpec>& followers) {
  std::vector<std::size_t> height(followers.size() + 1, 0);
  std::vector<std::size_t> depth(followers.size() + 1, 0);
  const auto index_of = [&](const std::string& name) -> std::size_t {
    if (name == kLeaderName) return 0;
    for (std::size_t i = 0; i < followers.size(); ++i) {
      if (followers[i].name == name) return i + 1;
    }
    return 0;
  };
  for (std::size_t i = 0; i < followers.size(); ++i) {
    std::size_t below = 1;
    for (std::size_t at = index_of(followers[i].parent);; at = index_of(followers[at - 1].parent), ++below) {
      height[at] = std::max(height[at], below);
      ++depth[i + 1];
      if (at == 0) break;
    }
  }
  std::size_t frames = height[0] >= 3 ? 7 * kLeaderFrameWeight : height[0] == 2 ? 3 * kLeaderFrameWeight : 0;
  for (std::size_t r = 1; r < height.size(); ++r) {
    if (height[r] >= 1) frames += 3;
    if (height[r] >= 2 && depth[r] == 1) frames += 4;
  }
  return frames;
}

PlanningParams coarse(std::vector<FollowerSpec> followers) {
  PlanningParams params;
  params.leader.path = PathKind::hermite;
  params.formation.shape = FormationShape::custom;
  params.formation.followers = std::move(followers);
  params.dt = 0.1;
  return params;
}

TEST(PlanWork, TreeFramesTheSamplerComputesAreWithinTheModel) {
  std::mt19937 random(20261224);
  for (int trial = 0; trial < 12; ++trial) {
    const Plan plan = make_plan(coarse(random_tree(random, 1 + static_cast<std::size_t>(trial) * 3, kTreeDepth, 6.0)));
    PlanSampler sampler(plan);
    for (std::size_t k = 0; k < plan.times.size(); ++k) static_cast<void>(sampler.at(plan.times[k]));
    const std::size_t samples = plan.times.size();
    EXPECT_EQ(tree_frames_per_sample(plan.followers), stencil_frames(plan.followers)) << trial;
    EXPECT_EQ(sampler.frames(), tree_frames_per_sample(plan.followers) * samples) << trial;
  }
}

// A chain costs each robot the same frames at any depth: three each but the last, whatever its length.
TEST(PlanWork, AChainsFramesPerSampleGrowWithItsLengthOnly) {
  for (const std::size_t length : {3u, 10u, 300u}) {
    std::vector<FollowerSpec> followers;
    for (std::size_t i = 0; i < length; ++i) {
      const std::string parent = i == 0 ? std::string(kLeaderName) : "c" + std::to_string(i - 1);
      followers.push_back({"c" + std::to_string(i), {-2.0, 0.0}, parent});
    }
    EXPECT_EQ(tree_frames_per_sample(followers), 3 * (length - 1) + 4 + 7 * kLeaderFrameWeight) << length;
    EXPECT_EQ(tree_frames_per_sample(followers), stencil_frames(followers)) << length;
  }
}

TEST(PlanWork, TheWorstAcceptedPlanDoesItsWorkWithinTheBudget) {
  std::mt19937 random(7);
  for (int trial = 0; trial < 7; ++trial) {
    PlanningParams params = coarse(random_tree(random, 4 + static_cast<std::size_t>(trial) * 5, kTreeDepth, 6.0));
    if (trial == 6) {
      // A chain 300 deep, behind a leader on a straight line (on a curve its turn rates would overflow).
      params.formation.followers.clear();
      for (int i = 0; i < 300; ++i) {
        params.formation.followers.push_back(
            {"c" + std::to_string(i), {-2.0, 0.5}, i == 0 ? std::string(kLeaderName) : "c" + std::to_string(i - 1)});
      }
      params.leader.path = PathKind::cubic;
      params.leader.goal = {60.0, 0.0, 0.0};
    }
    const double duration = unscaled_duration(params);
    const std::vector<FollowerSpec> followers = formation_followers(params.formation);
    const double estimate = plan_pass_units(std::floor(duration / params.dt) + 2.0, followers.size() + 1,
                                            tree_frames_per_sample(followers), false);
    params.max_samples = estimate;
    double counted = 0.0;
    static_cast<void>(make_plan(params, [&](double, double units) { counted = units; }));
    EXPECT_GT(counted, 0.0);
    EXPECT_LE(counted, params.max_samples) << trial;
    params.max_samples = estimate - 1.0;
    EXPECT_THROW(static_cast<void>(make_plan(params)), ParameterError) << trial;
  }
}

// A small formation's pass is mostly the leader's own sample: a goal 10⁶ m away at 1 m/s is 10⁸ samples,
// which the default budget refuses before any work; 10⁵ m fits it.
TEST(PlanWork, AFarGoalIsRefusedByTheDefaultBudgetForItsLeadersSamples) {
  PlanningParams params;
  params.leader.start = {0.0, 0.0, 0.0};
  params.leader.goal = {1e6, 0.0, 0.0};
  test_support::expect_parameter_error(
      [&] { static_cast<void>(make_plan(params)); }, "dt", "sampling the plan would need 13000052",
      " samples (3 robots and 10 units of the leader's path per sample × 1000004 s / 0.01 s; limit 1000000000, "
      "raise it with --max-samples)");
  params.leader.goal = {1e5, 0.0, 0.0};
  const std::vector<FollowerSpec> followers = formation_followers(params.formation);
  EXPECT_NO_THROW(
      require_pass_budget(params, unscaled_duration(params), followers, false, 0.0, "dt", "sampling"));
}

TEST(PlanWork, TimeScalingPassesTogetherDoTheirWorkWithinTheBudget) {
  PlanningParams params = coarse({{"a", {-5.0, 0.0}, "leader"}, {"b", {-5.0, 3.0}, "a"}, {"c", {-5.0, -3.0}, "a"}});
  params.leader.time_scaling = TimeScaling::automatic;
  params.robot.max_wheel_speed = 1.05;  // the outer followers break it: time scaling re-plans
  double full = 0.0;
  const Plan scaled = make_plan(params, [&](double, double units) { full = units; });
  ASSERT_GE(scaled.time_scaling.iterations, 1);
  int accepted = 0;
  int refused = 0;
  // Budgets from an eighth of the full plan's work up to exactly it: the last is accepted.
  std::vector<double> budgets;
  for (double budget = full / 8.0; budget < full; budget *= 1.1) budgets.push_back(budget);
  budgets.push_back(full);
  for (const double budget : budgets) {
    params.max_samples = budget;
    double counted = 0.0;
    try {
      static_cast<void>(make_plan(params, [&](double, double units) { counted = units; }));
      EXPECT_LE(counted, budget);
      ++accepted;
    } catch (const ParameterError& error) {
      // Refused before the first pass, or before the re-plan that would pass the budget.
      EXPECT_TRUE(error.field() == "dt" || error.field() == "leader.time_scaling") << error.what();
      EXPECT_NE(std::string(error.what()).find("limit " + format_value(budget)), std::string::npos) << error.what();
      EXPECT_LE(counted, budget);
      ++refused;
    }
  }
  EXPECT_GT(accepted, 0);
  EXPECT_GT(refused, 0);
}

TEST(PlanWork, RobotsOnTopOfEachOtherAreRefusedForTheirPairsBeforeThePass) {
  // 1500 followers of one follower, all at one offset: about 1.1e6 pairs at every sample of a tree.
  std::vector<FollowerSpec> followers{{"a", {-1.0, 0.0}, "leader"}};
  for (int i = 0; i < 1500; ++i) followers.push_back({"f" + std::to_string(i), {-1.0, 0.0}, "a"});
  PlanningParams params = coarse(followers);
  double counted = 0.0;
  try {
    static_cast<void>(make_plan(params, [&](double, double units) { counted = units; }));
    ADD_FAILURE() << "accepted";
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), "formation.followers");
    const std::string message = error.what();
    EXPECT_NE(message.find("pairs of robots within 0.001 m of each other at "), std::string::npos) << message;
    EXPECT_NE(message.find("at most 1000000 pairs in any case"), std::string::npos) << message;
  }
  EXPECT_EQ(counted, 0.0);  // no pass began
  followers.resize(100);    // 4950 pairs, within the budget: planned
  params = coarse(followers);
  EXPECT_EQ(make_plan(params).closest.distance_m, 0.0);
}

}  // namespace
}  // namespace formation
