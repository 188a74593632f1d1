// Formations of any size and trees of leaders. The shapes are checked against their
// geometric definitions; a planned formation against the rigid-body invariant (every pairwise distance
// is constant when every follower follows the leader); a tree against the composition of its frame
// transforms, eq (15) applied at each level with the plan's own reference headings; and refusals of
// malformed trees by their messages, from the library and from a scenario file.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/formation_shape.hpp"
#include "formation/planning/plan.hpp"
#include "support/expect_scenario_error.hpp"
#include "support/sampled_plan.hpp"
#include "support/scenarios.hpp"

namespace formation {
namespace {

constexpr std::uint64_t kSeed = 5005;
constexpr double kOffsetTolerance = 1e-12;      // m, offsets computed from spacing by a few operations
constexpr double kRigidTolerance = 1e-9;        // relative to the distance (at least 1 m)
constexpr double kCompositionTolerance = 1e-9;  // m
constexpr double kPlanDt = 0.05;                // s: coarser than the default, the invariants do not depend on it

Eigen::Matrix2d rotation(double angle) {
  return (Eigen::Matrix2d() << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle)).finished();
}

Eigen::Vector2d position(const ReferenceState& state) { return {state.x, state.y}; }

// A curvy leader path, turning both ways, short enough to plan quickly under sanitizers.
Scenario curvy_scenario() {
  Scenario scenario = test_support::curvy(kPlanDt);
  scenario.robot.min_separation = 0.0;
  return scenario;
}

FormationParams shape_params(FormationShape shape, int count) {
  FormationParams params;
  params.shape = shape;
  params.count = count;
  params.spacing = 3.0;
  params.side = 4.0;
  params.columns = 4;
  return params;
}

// ---------------------------------------------------------------------------------------------------
// The shapes' geometry.

std::vector<Eigen::Vector2d> offsets_with_leader(const std::vector<FollowerSpec>& followers) {
  std::vector<Eigen::Vector2d> points{Eigen::Vector2d::Zero()};
  for (const FollowerSpec& f : followers) points.push_back(f.offset);
  return points;
}

void expect_distinct_unique_and_rooted(const std::vector<FollowerSpec>& followers, const std::string& label) {
  std::set<std::string> names;
  for (const FollowerSpec& f : followers) {
    EXPECT_TRUE(names.insert(f.name).second) << label << ": duplicate name " << f.name;
    EXPECT_NE(f.name, "leader") << label;
    EXPECT_EQ(f.parent, "leader") << label;
  }
  const auto points = offsets_with_leader(followers);
  for (std::size_t i = 0; i < points.size(); ++i) {
    for (std::size_t j = i + 1; j < points.size(); ++j) {
      EXPECT_GT((points[i] - points[j]).norm(), 1e-6) << label << ": robots " << i << " and " << j << " coincide";
    }
  }
}

TEST(FormationShapes, TriangleIsThePapersEquilateralTriangleBehindTheLeader) {
  const auto followers = formation_followers(shape_params(FormationShape::triangle, 7));
  ASSERT_EQ(followers.size(), 2U);
  EXPECT_EQ(followers[0].name, "left");
  EXPECT_EQ(followers[1].name, "right");
  const double d = 4.0;
  EXPECT_NEAR(followers[0].offset.norm(), d, kOffsetTolerance);
  EXPECT_NEAR(followers[1].offset.norm(), d, kOffsetTolerance);
  EXPECT_NEAR((followers[0].offset - followers[1].offset).norm(), d, kOffsetTolerance);
  EXPECT_LT(followers[0].offset.x(), 0.0);  // behind
  EXPECT_GT(followers[0].offset.y(), 0.0);  // left
  EXPECT_LT(followers[1].offset.y(), 0.0);  // right
}

TEST(FormationShapes, DiamondIsARhombusOfSideD) {
  const auto followers = formation_followers(shape_params(FormationShape::diamond, 7));
  ASSERT_EQ(followers.size(), 3U);
  expect_distinct_unique_and_rooted(followers, "diamond");
  const double d = 4.0;
  const Eigen::Vector2d& left = followers[0].offset;
  const Eigen::Vector2d& right = followers[1].offset;
  const Eigen::Vector2d& rear = followers[2].offset;
  EXPECT_EQ(followers[2].name, "rear");
  EXPECT_NEAR(left.norm(), d, kOffsetTolerance);
  EXPECT_NEAR(right.norm(), d, kOffsetTolerance);
  EXPECT_NEAR((rear - left).norm(), d, kOffsetTolerance);
  EXPECT_NEAR((rear - right).norm(), d, kOffsetTolerance);
  EXPECT_NEAR(rear.y(), 0.0, kOffsetTolerance);
  EXPECT_LT(rear.x(), left.x());
}

TEST(FormationShapes, LineColumnWedgeAndGridForManySizes) {
  for (const int count : {1, 2, 3, 7, 20, 51}) {
    const double spacing = 3.0;
    {
      const auto followers = formation_followers(shape_params(FormationShape::line, count));
      ASSERT_EQ(followers.size(), static_cast<std::size_t>(count));
      expect_distinct_unique_and_rooted(followers, "line");
      std::vector<double> lateral{0.0};
      for (const FollowerSpec& f : followers) {
        EXPECT_NEAR(f.offset.x(), 0.0, kOffsetTolerance);
        lateral.push_back(f.offset.y());
      }
      std::sort(lateral.begin(), lateral.end());
      // Abreast, neighbours `spacing` apart, the leader in the middle (one more on the left for odd counts).
      for (std::size_t i = 1; i < lateral.size(); ++i)
        EXPECT_NEAR(lateral[i] - lateral[i - 1], spacing, kOffsetTolerance);
      EXPECT_NEAR(lateral.back() + lateral.front(), (count % 2 == 1) ? spacing : 0.0, kOffsetTolerance);
    }
    {
      const auto followers = formation_followers(shape_params(FormationShape::column, count));
      ASSERT_EQ(followers.size(), static_cast<std::size_t>(count));
      expect_distinct_unique_and_rooted(followers, "column");
      for (std::size_t k = 0; k < followers.size(); ++k) {
        EXPECT_NEAR(followers[k].offset.x(), -spacing * static_cast<double>(k + 1), kOffsetTolerance);
        EXPECT_NEAR(followers[k].offset.y(), 0.0, kOffsetTolerance);
      }
    }
    {
      const auto followers = formation_followers(shape_params(FormationShape::wedge, count));
      ASSERT_EQ(followers.size(), static_cast<std::size_t>(count));
      expect_distinct_unique_and_rooted(followers, "wedge");
      std::vector<double> left_arm{0.0};
      std::vector<double> right_arm{0.0};
      for (const FollowerSpec& f : followers) {
        // Every follower on an arm at 30° from the leader's backward axis.
        EXPECT_NEAR(std::atan2(std::abs(f.offset.y()), -f.offset.x()), deg_to_rad(30.0), 1e-12) << f.name;
        (f.offset.y() > 0.0 ? left_arm : right_arm).push_back(f.offset.norm());
      }
      for (auto* arm : {&left_arm, &right_arm}) {
        std::sort(arm->begin(), arm->end());
        for (std::size_t i = 1; i < arm->size(); ++i) EXPECT_NEAR((*arm)[i] - (*arm)[i - 1], spacing, 1e-12);
      }
      EXPECT_EQ(left_arm.size() - 1, static_cast<std::size_t>((count + 1) / 2));
    }
    for (const int columns : {1, 2, 4, 5}) {
      FormationParams params = shape_params(FormationShape::grid, count);
      params.columns = columns;
      const auto followers = formation_followers(params);
      ASSERT_EQ(followers.size(), static_cast<std::size_t>(count));
      const std::string label = "grid columns " + std::to_string(columns);
      expect_distinct_unique_and_rooted(followers, label);
      // On a lattice of `spacing`, at most `columns` robots per row, rows filled front to back, the
      // leader in row 0.
      std::map<int, int> per_row{{0, 1}};
      double min_lateral = 0.0;
      double max_lateral = 0.0;
      for (const FollowerSpec& f : followers) {
        const double row = -f.offset.x() / spacing;
        const double column = f.offset.y() / spacing;
        EXPECT_NEAR(row, std::round(row), 1e-12) << label;
        EXPECT_NEAR(column, std::round(column), 1e-12) << label;
        EXPECT_GE(row, -1e-12) << label;
        ++per_row[static_cast<int>(std::lround(row))];
        min_lateral = std::min(min_lateral, f.offset.y());
        max_lateral = std::max(max_lateral, f.offset.y());
      }
      EXPECT_LE(max_lateral - min_lateral, spacing * (columns - 1) + 1e-12) << label;
      const int rows = static_cast<int>(per_row.size());
      EXPECT_EQ(rows, count / columns + 1) << label;
      for (const auto& [row, n] : per_row) {
        EXPECT_LE(n, columns) << label;
        if (row < rows - 1) {
          EXPECT_EQ(n, columns) << label << ": row " << row << " is not full";
        }
      }
    }
  }
}

TEST(FormationShapes, CountOutsideItsRangeIsRefusedNamingTheKey) {
  for (const FormationShape shape :
       {FormationShape::line, FormationShape::column, FormationShape::wedge, FormationShape::grid}) {
    for (const int count : {0, -3, 50001}) {  // formation.count is within [1, 50000]
      try {
        static_cast<void>(formation_followers(shape_params(shape, count)));
        ADD_FAILURE() << to_string(shape) << " accepted count " << count;
      } catch (const ParameterError& error) {
        EXPECT_EQ(error.field(), "formation.count") << error.what();
        EXPECT_NE(std::string(error.what()).find(std::to_string(count)), std::string::npos) << error.what();
      }
    }
  }
  FormationParams grid = shape_params(FormationShape::grid, 5);
  grid.columns = 0;
  EXPECT_THROW(
      {
        try {
          static_cast<void>(formation_followers(grid));
        } catch (const ParameterError& error) {
          EXPECT_EQ(error.field(), "formation.columns");
          throw;
        }
      },
      ParameterError);
}

TEST(FormationValidation, EverySizeIsCheckedEvenWhereTheShapeDoesNotUseIt) {
  // A triangle has no spacing and a column no side, but a wrong value written for either is refused,
  // not silently ignored.
  for (const FormationShape shape : {FormationShape::triangle, FormationShape::line, FormationShape::column,
                                     FormationShape::wedge, FormationShape::diamond, FormationShape::grid}) {
    const auto expect_refused = [&](FormationParams params, const std::string& field, const std::string& part) {
      try {
        params.validate();
        ADD_FAILURE() << to_string(shape) << " accepted a bad " << field;
      } catch (const ParameterError& error) {
        EXPECT_EQ(error.field(), field) << to_string(shape);
        EXPECT_NE(std::string(error.what()).find(part), std::string::npos) << error.what();
      }
    };
    FormationParams params = shape_params(shape, 4);
    params.side = -10.0;
    expect_refused(params, "formation.side", "-10 must be greater than 0");
    params = shape_params(shape, 4);
    params.spacing = 0.0;
    expect_refused(params, "formation.spacing", "0 must be greater than 0");
    params = shape_params(shape, 4);
    params.columns = 0;
    expect_refused(params, "formation.columns", "0 must be at least 1");
  }
}

// ---------------------------------------------------------------------------------------------------
// A planned formation whose followers all follow the leader moves as a rigid body.

void expect_rigid(const Plan& plan, const std::string& label) {
  std::size_t worst_i = 0;
  std::size_t worst_j = 0;
  double worst = 0.0;
  const std::vector<SampledRobot> samples = sample_plan(plan);
  for (std::size_t i = 0; i < plan.robots.size(); ++i) {
    for (std::size_t j = i + 1; j < plan.robots.size(); ++j) {
      const auto& a = samples[i].states;
      const auto& b = samples[j].states;
      ASSERT_EQ(a.size(), plan.times.size());
      ASSERT_EQ(b.size(), plan.times.size());
      const double desired = (position(a.front()) - position(b.front())).norm();
      // The distance at t = 0 is the distance of the offsets (R(θ) is a rotation).
      const Eigen::Vector2d oi = plan.robots[i].offset;
      const Eigen::Vector2d oj = plan.robots[j].offset;
      EXPECT_NEAR(desired, (oi - oj).norm(), kRigidTolerance * std::max(1.0, desired)) << label;
      for (std::size_t k = 0; k < a.size(); ++k) {
        const double error = std::abs((position(a[k]) - position(b[k])).norm() - desired) / std::max(1.0, desired);
        if (error > worst) worst = error, worst_i = i, worst_j = j;
      }
    }
  }
  EXPECT_LT(worst, kRigidTolerance) << label << ": " << plan.robots[worst_i].name << "–" << plan.robots[worst_j].name;
}

TEST(FormationPlan, EveryShapeMovesAsARigidBody) {
  struct Case {
    FormationShape shape;
    int count;
    std::size_t robots;
  };
  const std::vector<Case> cases{{FormationShape::line, 20, 21},  {FormationShape::column, 20, 21},
                                {FormationShape::wedge, 20, 21}, {FormationShape::grid, 20, 21},
                                {FormationShape::diamond, 0, 4}, {FormationShape::triangle, 0, 3}};
  for (const Case& c : cases) {
    Scenario scenario = curvy_scenario();
    scenario.formation = shape_params(c.shape, c.count == 0 ? 2 : c.count);
    const Plan plan = plan_scenario(scenario);
    const std::string label = to_string(c.shape);
    ASSERT_EQ(plan.robots.size(), c.robots) << label;
    ASSERT_EQ(plan.followers.size(), c.robots - 1) << label;
    EXPECT_EQ(plan.robots[0].name, "leader");
    std::set<std::string> names;
    for (const RobotPlan& robot : plan.robots)
      EXPECT_TRUE(names.insert(robot.name).second) << label << " " << robot.name;
    for (std::size_t i = 1; i < plan.robots.size(); ++i) {
      EXPECT_EQ(plan.robots[i].parent, "leader") << label;
      EXPECT_EQ(plan.index_of(plan.robots[i].name), std::optional<std::size_t>(i)) << label;
    }
    expect_rigid(plan, label);
    // Eq (15) directly, at every sample: p_f = p_L + R(θ_L)·o.
    const std::vector<SampledRobot> samples = sample_plan(plan);
    double worst = 0.0;
    for (std::size_t i = 1; i < plan.robots.size(); ++i) {
      for (std::size_t k = 0; k < plan.times.size(); ++k) {
        const ReferenceState& leader = samples[0].states[k];
        const Eigen::Vector2d expected = position(leader) + rotation(leader.heading) * plan.robots[i].offset;
        worst = std::max(worst, (position(samples[i].states[k]) - expected).norm());
      }
    }
    EXPECT_LT(worst, kCompositionTolerance) << label;
  }
}

// ---------------------------------------------------------------------------------------------------
// Trees of leaders.

TEST(FormationTree, DepthThreeComposesItsTransforms) {
  Scenario scenario = curvy_scenario();
  scenario.formation.shape = FormationShape::custom;
  // Listed out of order on purpose: the plan must place each after its own leader.
  scenario.formation.followers = {
      {"charlie", {-2.5, 1.0}, "bravo"}, {"alpha", {-4.0, 3.0}, "leader"}, {"bravo", {-3.0, -2.0}, "alpha"}};
  const Plan plan = plan_scenario(scenario);
  const std::optional<std::size_t> alpha = plan.index_of("alpha");
  const std::optional<std::size_t> bravo = plan.index_of("bravo");
  const std::optional<std::size_t> charlie = plan.index_of("charlie");
  ASSERT_EQ(plan.robots.size(), 4U);
  ASSERT_TRUE(alpha && bravo && charlie);
  const std::size_t a = *alpha;
  const std::size_t b = *bravo;
  const std::size_t c = *charlie;
  ASSERT_LT(a, b);
  ASSERT_LT(b, c);
  EXPECT_EQ(plan.robots[a].parent, "leader");
  EXPECT_EQ(plan.robots[b].parent, "alpha");
  EXPECT_EQ(plan.robots[c].parent, "bravo");
  EXPECT_TRUE(plan.robots[b].offset.isApprox(Eigen::Vector2d(-3.0, -2.0)));
  // (Feasibility is not the point here: at the waypoint a Hermite route's curvature jumps, and so do the
  // followers' wheel speeds.)

  const auto expect_composed = [&](const ReferenceState& parent, const ReferenceState& child,
                                   const Eigen::Vector2d& offset, const std::string& label) {
    const Eigen::Vector2d expected = position(parent) + rotation(parent.heading) * offset;
    EXPECT_LT((position(child) - expected).norm(), kCompositionTolerance) << label << " at t = " << child.t;
  };
  const std::vector<SampledRobot> samples = sample_plan(plan);
  std::mt19937_64 rng(kSeed);
  std::uniform_int_distribution<std::size_t> sample(0, plan.times.size() - 1);
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t k = trial == 0 ? 0 : (trial == 1 ? plan.times.size() - 1 : sample(rng));
    expect_composed(samples[0].states[k], samples[a].states[k], {-4.0, 3.0}, "alpha from leader");
    expect_composed(samples[a].states[k], samples[b].states[k], {-3.0, -2.0}, "bravo from alpha");
    expect_composed(samples[b].states[k], samples[c].states[k], {-2.5, 1.0}, "charlie from bravo");
  }
  // Between samples too, with reference_at.
  std::uniform_real_distribution<double> time(0.0, plan.leader.duration());
  for (int trial = 0; trial < 50; ++trial) {
    const double t = time(rng);
    expect_composed(reference_at(plan, 0, t), reference_at(plan, a, t), {-4.0, 3.0}, "alpha from leader");
    expect_composed(reference_at(plan, a, t), reference_at(plan, b, t), {-3.0, -2.0}, "bravo from alpha");
    expect_composed(reference_at(plan, b, t), reference_at(plan, c, t), {-2.5, 1.0}, "charlie from bravo");
  }
  // A tree is not the rigid formation of the summed offsets: in the turns the followers' headings
  // differ from the leader's, so charlie swings away from where the leader's frame would put it.
  double largest_swing = 0.0;
  double largest_heading_gap = 0.0;
  const Eigen::Vector2d summed(-9.5, 2.0);
  for (std::size_t k = 0; k < plan.times.size(); ++k) {
    const ReferenceState& leader = samples[0].states[k];
    largest_swing = std::max(
        largest_swing, (position(samples[c].states[k]) - position(leader) - rotation(leader.heading) * summed).norm());
    largest_heading_gap =
        std::max(largest_heading_gap, std::abs(wrap_angle(samples[b].states[k].heading - leader.heading)));
  }
  EXPECT_GT(largest_swing, 0.1);
  EXPECT_GT(largest_heading_gap, deg_to_rad(1.0));
}

TEST(FormationTree, ReferenceVelocitiesMatchTheMotionOfItsPositions) {
  // The exact v and ω of a robot deep in a tree rest on its leaders' frames; check them against central
  // differences of reference_at's positions and headings.
  Scenario scenario = curvy_scenario();
  scenario.formation.shape = FormationShape::custom;
  scenario.formation.followers = {
      {"alpha", {-4.0, 3.0}, "leader"}, {"bravo", {-3.0, -2.0}, "alpha"}, {"charlie", {-2.5, 1.0}, "bravo"}};
  const Plan plan = plan_scenario(scenario);
  std::mt19937_64 rng(kSeed + 1);
  std::uniform_real_distribution<double> time(1.0, plan.leader.duration() - 1.0);
  constexpr double h = 1e-4;
  for (int trial = 0; trial < 40; ++trial) {
    const double t = time(rng);
    for (std::size_t r = 1; r < plan.robots.size(); ++r) {
      const ReferenceState before = reference_at(plan, r, t - h);
      const ReferenceState now = reference_at(plan, r, t);
      const ReferenceState after = reference_at(plan, r, t + h);
      const Eigen::Vector2d velocity = (position(after) - position(before)) / (2.0 * h);
      const Eigen::Vector2d expected = now.v * Eigen::Vector2d(std::cos(now.heading), std::sin(now.heading));
      EXPECT_LT((velocity - expected).norm(), 1e-5) << plan.robots[r].name << " at t = " << t;
      const double omega = wrap_angle(after.heading - before.heading) / (2.0 * h);
      EXPECT_NEAR(omega, now.omega, 1e-4) << plan.robots[r].name << " at t = " << t;
    }
  }
}

TEST(FormationTree, DeepFollowersStartAndStopFacingTheWayTheyMove) {
  // Where the formation stands still (the plan's first and last instants) a follower's heading is the
  // direction it is about to move or has just moved in, and its curvature the limit of its path's: deep in
  // a tree too, where a turn rate taken from vanishing speeds would blow up. Checked against the
  // direction of the positions' own chords.
  Scenario scenario = curvy_scenario();
  scenario.formation.shape = FormationShape::custom;
  scenario.formation.followers = {
      {"f1", {-4.0, 1.0}, "leader"}, {"f2", {-4.0, -1.0}, "f1"}, {"f3", {-4.0, 1.0}, "f2"}, {"f4", {-4.0, 0.0}, "f3"}};
  const Plan plan = plan_scenario(scenario);
  const std::vector<SampledRobot> samples = sample_plan(plan);
  const double end = plan.leader.duration();
  constexpr double kChordTime = 1e-4;         // s: the chord's direction is the motion's within κ·|chord|
  constexpr double kHeadingTolerance = 1e-2;  // rad: the positions near rest are known to ~1e-12 m
  // dκ/ds is below 1e-2 /m² here and a sample moves the robot less than 5 cm: a sample-to-sample change
  // in κ above this is no curvature of the path.
  constexpr double kCurvatureStep = 1e-3;  // 1/m
  for (std::size_t r = 1; r < plan.robots.size(); ++r) {
    const std::string& name = plan.robots[r].name;
    for (int k = 0; k <= 100; ++k) {
      for (const bool starting : {true, false}) {
        const double t = starting ? 0.01 * k : end - 0.01 * k;
        const double t0 = starting ? t : t - kChordTime;
        const Eigen::Vector2d chord =
            position(reference_at(plan, r, t0 + kChordTime)) - position(reference_at(plan, r, t0));
        const double moving = std::atan2(chord.y(), chord.x());
        EXPECT_LT(std::abs(wrap_angle(reference_at(plan, r, t).heading - moving)), kHeadingTolerance)
            << name << " at t = " << t;
      }
    }
    const std::vector<ReferenceState>& states = samples[r].states;
    for (std::size_t k = 1; k < states.size(); ++k) {
      if (states[k].t > 1.0 && states[k].t < end - 1.0) continue;
      EXPECT_LT(std::abs(states[k].curvature - states[k - 1].curvature), kCurvatureStep)
          << name << " at t = " << states[k].t;
      EXPECT_LT(std::abs(wrap_angle(states[k].heading - states[k - 1].heading)), kHeadingTolerance)
          << name << " at t = " << states[k].t;
    }
    EXPECT_EQ(states.back().v, 0.0) << name;
    EXPECT_EQ(states.back().omega, 0.0) << name;
  }
}

// Runs formation_followers on a custom list and returns the error, or fails.
ParameterError refusal_of(const std::vector<FollowerSpec>& followers) {
  FormationParams params;
  params.shape = FormationShape::custom;
  params.followers = followers;
  try {
    static_cast<void>(formation_followers(params));
  } catch (const ParameterError& error) {
    return error;
  }
  ADD_FAILURE() << "formation_followers accepted a malformed tree";
  return ParameterError("", "");
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(FormationTree, MalformedTreesAreRefusedNamingTheRobots) {
  {
    const ParameterError error = refusal_of({{"alpha", {-3.0, 0.0}, "bravo"}, {"bravo", {-3.0, 0.0}, "alpha"}});
    EXPECT_EQ(error.field(), "formation.followers");
    EXPECT_TRUE(contains(error.what(), "cycle")) << error.what();
    EXPECT_TRUE(contains(error.what(), "alpha")) << error.what();
    EXPECT_TRUE(contains(error.what(), "bravo")) << error.what();
  }
  {
    // A cycle below a valid branch names only the robots in (or hanging off) the cycle.
    const ParameterError error = refusal_of(
        {{"alpha", {-3.0, 0.0}, "leader"}, {"bravo", {-3.0, 0.0}, "charlie"}, {"charlie", {-3.0, 0.0}, "bravo"}});
    EXPECT_TRUE(contains(error.what(), "bravo")) << error.what();
    EXPECT_TRUE(contains(error.what(), "charlie")) << error.what();
    EXPECT_FALSE(contains(error.what(), "alpha")) << error.what();
  }
  {
    const ParameterError error = refusal_of({{"alpha", {-3.0, 0.0}, "alpha"}});
    EXPECT_TRUE(contains(error.what(), "cycle")) << error.what();
    EXPECT_TRUE(contains(error.what(), "alpha")) << error.what();
  }
  {
    const ParameterError error = refusal_of({{"alpha", {-3.0, 0.0}, "leader"}, {"bravo", {-3.0, 0.0}, "ghost"}});
    EXPECT_EQ(error.field(), "formation.followers[1].leader");
    EXPECT_TRUE(contains(error.what(), "\"ghost\"")) << error.what();
  }
  {
    const ParameterError error = refusal_of({{"alpha", {-3.0, 0.0}, "leader"}, {"alpha", {-6.0, 0.0}, "leader"}});
    EXPECT_EQ(error.field(), "formation.followers[1].name");
    EXPECT_TRUE(contains(error.what(), "\"alpha\"")) << error.what();
  }
  {
    const ParameterError error = refusal_of({{"leader", {-3.0, 0.0}, "leader"}});
    EXPECT_EQ(error.field(), "formation.followers[0].name");
    EXPECT_TRUE(contains(error.what(), "\"leader\"")) << error.what();
  }
}

TEST(FormationTree, MalformedTreesInAFileAreRefusedWithFileAndLine) {
  struct Case {
    std::string followers;  // the lines of the list
    int line;
    std::string key;
    std::vector<std::string> names;
  };
  const std::vector<Case> cases{
      {"    - {name: alpha, x: -3.0, y: 0.0, leader: bravo}\n"
       "    - {name: bravo, x: -3.0, y: 0.0, leader: alpha}\n",
       3,
       "formation.followers",
       {"alpha", "bravo", "cycle"}},
      {"    - {name: alpha, x: -3.0, y: 0.0}\n"
       "    - {name: bravo, x: -3.0, y: 0.0, leader: ghost}\n",
       5,
       "formation.followers[1].leader",
       {"ghost"}},
      {"    - {name: alpha, x: -3.0, y: 0.0}\n"
       "    - {name: alpha, x: -6.0, y: 0.0}\n",
       5,
       "formation.followers[1].name",
       {"alpha"}},
      {"    - {name: leader, x: -3.0, y: 0.0}\n", 4, "formation.followers[0].name", {"leader"}},
  };
  for (const Case& c : cases) {
    test_support::expect_scenario_error("formation:\n  shape: custom\n  followers:\n" + c.followers, "tree.yaml",
                                        c.line, c.key, c.names);
  }
}

TEST(FormationTree, ATreeFromAFilePlansLikeTheSameTreeBuiltInCode) {
  const std::string text =
      "leader:\n"
      "  path: hermite\n"
      "  start: {x: 0.0, y: 0.0, heading_deg: 0.0}\n"
      "  waypoints:\n"
      "    - {x: 30.0, y: 15.0}\n"
      "  goal: {x: 60.0, y: 0.0, heading_deg: -30.0}\n"
      "robot:\n"
      "  min_separation: 0.0\n"
      "sim:\n"
      "  dt: 0.05\n"
      "formation:\n"
      "  followers:\n"
      "    - {name: charlie, x: -2.5, y: 1.0, leader: bravo}\n"
      "    - {name: alpha, x: -4.0, y: 3.0}\n"
      "    - {name: bravo, x: -3.0, y: -2.0, leader: alpha}\n";
  const Scenario from_file = io::parse_scenario(text, "tree.yaml");
  EXPECT_EQ(from_file.formation.shape, FormationShape::custom);
  Scenario in_code = curvy_scenario();
  in_code.formation.shape = FormationShape::custom;
  in_code.formation.followers = {
      {"charlie", {-2.5, 1.0}, "bravo"}, {"alpha", {-4.0, 3.0}, "leader"}, {"bravo", {-3.0, -2.0}, "alpha"}};
  const Plan a = plan_scenario(from_file);
  const Plan b = plan_scenario(in_code);
  ASSERT_EQ(a.robots.size(), b.robots.size());
  ASSERT_EQ(a.times.size(), b.times.size());
  const std::vector<SampledRobot> a_samples = sample_plan(a);
  const std::vector<SampledRobot> b_samples = sample_plan(b);
  for (std::size_t r = 0; r < a.robots.size(); ++r) {
    EXPECT_EQ(a.robots[r].name, b.robots[r].name);
    ASSERT_EQ(a_samples[r].states.size(), b_samples[r].states.size());
    EXPECT_EQ(a_samples[r].states.back().x, b_samples[r].states.back().x);
    EXPECT_EQ(a_samples[r].states.back().y, b_samples[r].states.back().y);
  }
}

}  // namespace
}  // namespace formation
