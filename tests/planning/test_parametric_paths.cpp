// Parametric paths beyond the paper's y(x) cubic: Hermite and quintic legs for any pair of
// headings, the tangent lengths that minimise the bending cost, and routes through waypoints.
// Checked against independent computations: the boundary conditions evaluated from the polynomial,
// atan2 of finite differences of the position, a brute-force scan of tangent lengths, the paper's cubic, the
// Catmull–Rom heading computed here from the points, and a polyline arc length.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <iostream>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/arc_length.hpp"
#include "formation/planning/path.hpp"
#include "formation/planning/plan.hpp"
#include "support/expect_parameter_error.hpp"
#include "support/expect_scenario_error.hpp"
#include "support/sampled_plan.hpp"
#include "support/scenarios.hpp"

namespace formation {
namespace {

using test_support::expect_parameter_refusal;

constexpr std::uint64_t kSeed = 20240505;
constexpr int kTrialsPerQuadrantPair = 4;      // 16 quadrant pairs × 4 = 64 random pose pairs per kind
constexpr double kPositionTolerance = 1e-9;    // m: end positions of polynomials with coefficients ≤ ~1e4
constexpr double kHeadingTolerance = 1e-9;     // rad
constexpr double kCurvatureTolerance = 1e-12;  // 1/m: exactly zero curvature, up to rounding
// Relative: κ·chord and distance/chord on a straight leg. The polynomial's terms reach ~1e2 × the chord
// and cancel to a straight line, so rounding leaves ~1e-13; 1e-9 leaves room without hiding a bend.
constexpr double kStraightTolerance = 1e-9;
// One-sided difference step in u and its tolerance on the heading (truncation ~h²·|p'''|/|p'|, rounding ~ε/h).
constexpr double kDifferenceStep = 1e-5;
constexpr double kDifferenceHeadingTolerance = 1e-6;
// best_tangent_lengths adds 1e-6·(ln² r0 + ln² r1) to the dimensionless cost L·∫κ² ds; over the searched
// ratios r ∈ [0.05, 4] that shifts the minimum by at most 2e-5.
constexpr double kCostAbsoluteTolerance = 2e-5;
constexpr double kCostRelativeTolerance = 1e-6;

const std::array<PathKind, 2> kParametricKinds{PathKind::hermite, PathKind::quintic};

double angle_difference(double a, double b) { return std::abs(wrap_angle(a - b)); }

Eigen::Vector2d position_of(const Pose2& pose) { return {pose.x, pose.y}; }

// Heading of the path at an end (u = 0 or 1) from positions alone, by the second-order one-sided
// difference p'(0) ≈ (−3p(0) + 4p(h) − p(2h))/(2h), independent of the polynomial's d1.
double difference_heading(const PolynomialSegment& leg, double u) {
  const double h = u < 0.5 ? kDifferenceStep : -kDifferenceStep;
  const Eigen::Vector2d delta =
      -3.0 * leg.derivative(u, 0) + 4.0 * leg.derivative(u + h, 0) - leg.derivative(u + 2.0 * h, 0);
  return std::atan2(h * delta.y(), h * delta.x());
}

PathPoint point_of(const PolynomialSegment& leg, double u) {
  return {leg.derivative(u, 0), leg.derivative(u, 1), leg.derivative(u, 2), leg.derivative(u, 3)};
}

// Checks a leg's boundary conditions: both poses exactly, and for a quintic zero curvature at both ends.
void expect_meets_poses(PathKind kind, const PolynomialSegment& leg, const Pose2& start, const Pose2& goal,
                        const std::string& label) {
  const PathPoint first = point_of(leg, 0.0);
  const PathPoint last = point_of(leg, 1.0);
  EXPECT_LT((first.position - position_of(start)).norm(), kPositionTolerance) << label;
  EXPECT_LT((last.position - position_of(goal)).norm(), kPositionTolerance) << label;
  EXPECT_LT(angle_difference(std::atan2(first.d1.y(), first.d1.x()), start.heading), kHeadingTolerance) << label;
  EXPECT_LT(angle_difference(std::atan2(last.d1.y(), last.d1.x()), goal.heading), kHeadingTolerance) << label;
  EXPECT_LT(angle_difference(difference_heading(leg, 0.0), start.heading), kDifferenceHeadingTolerance) << label;
  EXPECT_LT(angle_difference(difference_heading(leg, 1.0), goal.heading), kDifferenceHeadingTolerance) << label;
  if (kind == PathKind::quintic) {
    EXPECT_LT(std::abs(first.curvature()), kCurvatureTolerance) << label;
    EXPECT_LT(std::abs(last.curvature()), kCurvatureTolerance) << label;
  }
}

// The smallest |p'(u)| over a fine grid, relative to the chord: a cusp (p' = 0) would leave the
// heading undefined and make the robot stop and turn on the spot.
double min_relative_speed(const PolynomialSegment& leg, double chord) {
  double smallest = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= 2000; ++i) smallest = std::min(smallest, leg.derivative(i / 2000.0, 1).norm() / chord);
  return smallest;
}

// Total turning of a leg, ∫κ ds (or ∫|κ| ds when `absolute`): the heading change unwrapped along a fine grid.
double total_turning(const PolynomialSegment& leg, bool absolute = false) {
  double turning = 0.0;
  double previous = std::atan2(leg.derivative(0.0, 1).y(), leg.derivative(0.0, 1).x());
  for (int i = 1; i <= 4000; ++i) {
    const Eigen::Vector2d d1 = leg.derivative(i / 4000.0, 1);
    const double heading = std::atan2(d1.y(), d1.x());
    const double change = wrap_angle(heading - previous);
    turning += absolute ? std::abs(change) : change;
    previous = heading;
  }
  return turning;
}

// A heading drawn uniformly inside quadrant q: 0 → (0°, 90°), 1 → (90°, 180°), 2 → (−180°, −90°),
// 3 → (−90°, 0°).
double heading_in_quadrant(std::mt19937_64& rng, int quadrant) {
  std::uniform_real_distribution<double> within(1.0, 89.0);
  const double base = std::array<double, 4>{0.0, 90.0, -180.0, -90.0}[static_cast<std::size_t>(quadrant)];
  return deg_to_rad(base + within(rng));
}

std::vector<std::pair<Pose2, Pose2>> random_pose_pairs(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> coordinate(-100.0, 100.0);
  std::vector<std::pair<Pose2, Pose2>> pairs;
  for (int q1 = 0; q1 < 4; ++q1) {
    for (int q2 = 0; q2 < 4; ++q2) {
      for (int trial = 0; trial < kTrialsPerQuadrantPair; ++trial) {
        Pose2 start{coordinate(rng), coordinate(rng), heading_in_quadrant(rng, q1)};
        Pose2 goal{coordinate(rng), coordinate(rng), heading_in_quadrant(rng, q2)};
        if (std::hypot(goal.x - start.x, goal.y - start.y) < 5.0) goal.x += 10.0;
        pairs.emplace_back(start, goal);
      }
    }
  }
  // The headings where tan θ of the paper's eq (2) breaks down, and the wrap-around at ±180°.
  const std::array<double, 6> special{0.0, 90.0, 180.0, -90.0, -179.999, 179.999};
  for (const double a : special) {
    for (const double b : special) pairs.push_back({{3.0, -7.0, deg_to_rad(a)}, {41.0, 22.0, deg_to_rad(b)}});
  }
  return pairs;
}

// Legs of every parametric kind between every `stride`-th pair of random_pose_pairs(seed), with tangent
// lengths drawn uniformly in [low, high] × the chord.
struct RandomLeg {
  PathKind kind;
  Pose2 start;
  Pose2 goal;
  TangentLengths lengths;
  PolynomialSegment leg;
};

std::string describe(PathKind kind, const Pose2& start, const Pose2& goal) {
  return to_string(kind) + " from (" + format_value(start.x) + ", " + format_value(start.y) + ", " +
         format_value(rad_to_deg(start.heading)) + " deg) to (" + format_value(goal.x) + ", " + format_value(goal.y) +
         ", " + format_value(rad_to_deg(goal.heading)) + " deg)";
}

std::vector<RandomLeg> random_legs(std::uint64_t seed, std::size_t stride, double low, double high) {
  const auto pairs = random_pose_pairs(seed);
  std::mt19937_64 rng(seed + 1);
  std::uniform_real_distribution<double> ratio(low, high);
  std::vector<RandomLeg> legs;
  for (const PathKind kind : kParametricKinds) {
    for (std::size_t i = 0; i < pairs.size(); i += stride) {
      const auto& [start, goal] = pairs[i];
      const double chord = std::hypot(goal.x - start.x, goal.y - start.y);
      const TangentLengths lengths{ratio(rng) * chord, ratio(rng) * chord};
      legs.push_back({kind, start, goal, lengths, make_leg(kind, start, goal, lengths)});
    }
  }
  return legs;
}

// ---------------------------------------------------------------------------------------------------
// The paper's Fig. 6 case: θ1 = 130°, θ2 = 80°, which eq (2) folds into the wrong quadrant.

const Pose2 kFig6Start{0.0, 0.0, deg_to_rad(130.0)};
const Pose2 kFig6Goal{100.0, 40.0, deg_to_rad(80.0)};

TEST(Fig6Headings, CubicIsRefusedNamingTheHeading) {
  expect_parameter_refusal([&] { static_cast<void>(make_cubic_path(kFig6Start, kFig6Goal)); },
                           "leader.start.heading_deg", "130");
}

TEST(Fig6Headings, ParametricPathStartsAt130AndEndsAt80Degrees) {
  for (const PathKind kind : kParametricKinds) {
    const Path path = make_route(kind, kFig6Start, {}, kFig6Goal);
    ASSERT_EQ(path.kind(), kind);
    ASSERT_EQ(path.segment_count(), 1U);
    const PathPoint first = path.evaluate(0.0);
    const PathPoint last = path.evaluate(path.parameter_end());
    // atan2 of the derivative, not the folded atan(dy/dx) of eq (16), which would give −50°.
    EXPECT_NEAR(rad_to_deg(std::atan2(first.d1.y(), first.d1.x())), 130.0, 1e-9) << to_string(kind);
    EXPECT_NEAR(rad_to_deg(std::atan2(last.d1.y(), last.d1.x())), 80.0, 1e-9) << to_string(kind);
    EXPECT_NEAR(rad_to_deg(first.heading()), 130.0, 1e-9) << to_string(kind);
    EXPECT_NEAR(rad_to_deg(last.heading()), 80.0, 1e-9) << to_string(kind);
    expect_meets_poses(kind, path.segments()[0], kFig6Start, kFig6Goal, to_string(kind));
  }
}

TEST(Fig6Headings, LeaderTrajectoryStartsAt130AndEndsAt80Degrees) {
  for (const PathKind kind : kParametricKinds) {
    Scenario scenario;
    scenario.leader.start = kFig6Start;
    scenario.leader.goal = kFig6Goal;
    scenario.leader.path = kind;
    scenario.sim.dt = 0.05;
    const Plan plan = plan_scenario(scenario);
    const std::vector<ReferenceState> leader = sample_plan(plan).at(0).states;
    ASSERT_GE(leader.size(), 3U);
    EXPECT_NEAR(rad_to_deg(leader.front().heading), 130.0, 1e-9) << to_string(kind);
    EXPECT_NEAR(rad_to_deg(leader.back().heading), 80.0, 1e-9) << to_string(kind);
    EXPECT_NEAR(leader.front().x, 0.0, 1e-9);
    EXPECT_NEAR(leader.front().y, 0.0, 1e-9);
    EXPECT_NEAR(leader.back().x, 100.0, 1e-9);
    EXPECT_NEAR(leader.back().y, 40.0, 1e-9);
    // Just after the start and just before the end, the direction of motion (from positions) agrees.
    const double first_motion = std::atan2(leader[1].y - leader[0].y, leader[1].x - leader[0].x);
    const double last_motion =
        std::atan2(leader.back().y - leader[leader.size() - 2].y, leader.back().x - leader[leader.size() - 2].x);
    EXPECT_LT(rad_to_deg(angle_difference(first_motion, kFig6Start.heading)), 1.0) << to_string(kind);
    EXPECT_LT(rad_to_deg(angle_difference(last_motion, kFig6Goal.heading)), 1.0) << to_string(kind);
  }
}

// ---------------------------------------------------------------------------------------------------
// Any pair of headings.

TEST(ParametricLeg, MeetsBothPosesForHeadingsInAllFourQuadrants) {
  const auto pairs = random_pose_pairs(kSeed);
  for (const PathKind kind : kParametricKinds) {
    double worst_speed = std::numeric_limits<double>::infinity();
    for (const auto& [start, goal] : pairs) {
      const std::string label = describe(kind, start, goal);
      const TangentLengths lengths = best_tangent_lengths(kind, start, goal);
      const double chord = std::hypot(goal.x - start.x, goal.y - start.y);
      for (const double length : {lengths.start, lengths.end}) {
        ASSERT_TRUE(std::isfinite(length)) << label;
        EXPECT_GE(length, kMinTangentRatio * chord * (1.0 - 1e-12)) << label;
        EXPECT_LE(length, kMaxTangentRatio * chord * (1.0 + 1e-12)) << label;
      }
      const PolynomialSegment leg = make_leg(kind, start, goal, lengths);
      expect_meets_poses(kind, leg, start, goal, label);
      const double speed = min_relative_speed(leg, chord);
      worst_speed = std::min(worst_speed, speed);
      EXPECT_GT(speed, 1e-3) << label << ": the leg has a cusp";
    }
    RecordProperty(to_string(kind) + "_min_relative_speed", format_value(worst_speed));
    std::cout << to_string(kind) << ": smallest |p'|/chord over " << pairs.size() << " legs " << worst_speed << "\n";
    // make_route without waypoints is the same single leg.
    for (std::size_t i = 0; i < pairs.size(); i += 5) {
      const auto& [start, goal] = pairs[i];
      const Path path = make_route(kind, start, {}, goal);
      ASSERT_EQ(path.segment_count(), 1U);
      const PolynomialSegment leg = make_leg(kind, start, goal, best_tangent_lengths(kind, start, goal));
      for (std::size_t k = 0; k < leg.coefficients.size(); ++k) {
        EXPECT_EQ(path.segments()[0].coefficients[k], leg.coefficients[k]) << describe(kind, start, goal);
      }
    }
  }
}

TEST(ParametricLeg, MakeLegMeetsPosesForAnyTangentLength) {
  // The boundary conditions hold by construction, whatever the tangent length.
  for (const auto& [kind, start, goal, lengths, leg] : random_legs(kSeed + 1, 4, kMinTangentRatio, kMaxTangentRatio)) {
    expect_meets_poses(kind, leg, start, goal, describe(kind, start, goal));
    // The tangent's length at each end is the one asked for: at u = 0 it is the coefficient c1 itself, at
    // u = 1 a sum of every coefficient that cancels to it, so it carries their rounding.
    EXPECT_NEAR(leg.derivative(0.0, 1).norm(), lengths.start, 1e-12 * lengths.start);
    EXPECT_NEAR(leg.derivative(1.0, 1).norm(), lengths.end, 1e-9 * lengths.end);
  }
}

TEST(ParametricLeg, UTurnTurnsLeftByHalfATurnWithoutALoop) {
  const Pose2 start{0.0, 0.0, 0.0};
  const Pose2 goal{0.0, 20.0, std::numbers::pi};
  for (const PathKind kind : kParametricKinds) {
    const Path path = make_route(kind, start, {}, goal);
    const PolynomialSegment& leg = path.segments()[0];
    expect_meets_poses(kind, leg, start, goal, to_string(kind));
    // A U-turn to the left: the heading sweeps +180°, the path goes out toward +x and comes back.
    EXPECT_NEAR(total_turning(leg), std::numbers::pi, 1e-6) << to_string(kind);
    double max_x = 0.0;
    for (int i = 0; i <= 200; ++i) max_x = std::max(max_x, leg.derivative(i / 200.0, 0).x());
    EXPECT_GT(max_x, 1.0) << to_string(kind);
    EXPECT_GT(min_relative_speed(leg, 20.0), 1e-3) << to_string(kind);
    // Mirror symmetry about y = 10: the path at u and at 1 − u are mirror images. The two tangent lengths
    // are searched independently and the cost is flat to rounding at its minimum, so they agree to ~1e-9
    // relative, not exactly: ~2e-8 m on this 20 m turn.
    for (int i = 0; i <= 20; ++i) {
      const double u = i / 20.0;
      const Eigen::Vector2d p = leg.derivative(u, 0);
      const Eigen::Vector2d q = leg.derivative(1.0 - u, 0);
      EXPECT_NEAR(p.x(), q.x(), 1e-7) << to_string(kind) << " u=" << u;
      EXPECT_NEAR(p.y(), 20.0 - q.y(), 1e-7) << to_string(kind) << " u=" << u;
    }
    // The whole plan works: the leader arrives at the goal heading the other way.
    Scenario scenario = test_support::leg(start, goal, FormationShape::column, 1, 3.0);
    scenario.leader.path = kind;
    scenario.sim.dt = 0.05;
    const Plan plan = plan_scenario(scenario);
    const ReferenceState end = sample_plan(plan).at(0).states.back();
    EXPECT_NEAR(end.x, 0.0, 1e-9);
    EXPECT_NEAR(end.y, 20.0, 1e-9);
    EXPECT_LT(angle_difference(end.heading, std::numbers::pi), 1e-9);
  }
}

TEST(ParametricLeg, StraightAlignedPosesGiveAStraightLine) {
  for (const PathKind kind : kParametricKinds) {
    for (const double heading_deg : {0.0, 37.0, 90.0, 135.0, 180.0, -120.0, -90.0}) {
      const double heading = deg_to_rad(heading_deg);
      const double chord = 42.0;
      const Pose2 start{5.0, -3.0, heading};
      const Pose2 goal{5.0 + chord * std::cos(heading), -3.0 + chord * std::sin(heading), heading};
      const Path path = make_route(kind, start, {}, goal);
      const PolynomialSegment& leg = path.segments()[0];
      const Eigen::Vector2d direction(std::cos(heading), std::sin(heading));
      const std::string label = to_string(kind) + " at " + format_value(heading_deg) + " deg";
      expect_meets_poses(kind, leg, start, goal, label);
      for (int i = 0; i <= 100; ++i) {
        const PathPoint point = point_of(leg, i / 100.0);
        EXPECT_LT(std::abs(point.curvature()) * chord, kStraightTolerance) << label;
        const Eigen::Vector2d from_start = point.position - position_of(start);
        const double off_line = std::abs(direction.x() * from_start.y() - direction.y() * from_start.x());
        EXPECT_LT(off_line / chord, kStraightTolerance) << label;
        // Monotone along the line: the path never doubles back.
        EXPECT_GT(point.d1.dot(direction), 0.0) << label;
      }
      EXPECT_LT(bending_energy(leg) * chord, 1e-20) << label;
    }
  }
}

// A brute-force minimisation of bending_cost over both tangent lengths on best_tangent_lengths' range
// [0.05, 4] × chord: a 60 × 60 log-spaced grid, then a fine 41 × 41 grid over the best cell's neighbours.
struct BruteForceMinimum {
  TangentLengths lengths;
  double cost{0.0};
};

BruteForceMinimum brute_force_tangents(PathKind kind, const Pose2& start, const Pose2& goal) {
  const double chord = std::hypot(goal.x - start.x, goal.y - start.y);
  const auto cost = [&](double l0, double l1) { return bending_cost(make_leg(kind, start, goal, {l0, l1})); };
  constexpr int kCoarse = 60;
  const double low = kMinTangentRatio * chord;
  const double step = std::log(kMaxTangentRatio / kMinTangentRatio) / kCoarse;
  BruteForceMinimum best{{low, low}, cost(low, low)};
  int best_i = 0;
  int best_j = 0;
  for (int i = 0; i <= kCoarse; ++i) {
    for (int j = 0; j <= kCoarse; ++j) {
      const double l0 = low * std::exp(step * i);
      const double l1 = low * std::exp(step * j);
      const double value = cost(l0, l1);
      if (value < best.cost) best = {{l0, l1}, value}, best_i = i, best_j = j;
    }
  }
  const auto range = [&](int index) {
    return std::pair{low * std::exp(step * std::max(0, index - 1)),
                     low * std::exp(step * std::min(kCoarse, index + 1))};
  };
  const auto [a0, b0] = range(best_i);
  const auto [a1, b1] = range(best_j);
  constexpr int kFine = 40;
  for (int i = 0; i <= kFine; ++i) {
    for (int j = 0; j <= kFine; ++j) {
      const double l0 = a0 + (b0 - a0) * i / kFine;
      const double l1 = a1 + (b1 - a1) * j / kFine;
      const double value = cost(l0, l1);
      if (value < best.cost) best = {{l0, l1}, value};
    }
  }
  return best;
}

TEST(BestTangentLengths, MinimiseTheBendingCostAgainstABruteForceScan) {
  std::vector<std::pair<Pose2, Pose2>> cases{{kFig6Start, kFig6Goal},
                                             {{0.0, 0.0, 0.0}, {0.0, 20.0, std::numbers::pi}},
                                             {{0.0, 0.0, deg_to_rad(30.0)}, {100.0, 40.0, deg_to_rad(80.0)}},
                                             {{0.0, 0.0, 0.0}, {30.0, 3.0, std::numbers::pi}},
                                             {{0.0, 0.0, 0.0}, {-30.0, 5.0, 0.0}}};
  const auto random = random_pose_pairs(kSeed + 3);
  for (std::size_t i = 0; i < random.size(); i += 10) cases.push_back(random[i]);
  double worst_excess = 0.0;
  for (const PathKind kind : kParametricKinds) {
    for (const auto& [start, goal] : cases) {
      const std::string label = describe(kind, start, goal);
      const TangentLengths lengths = best_tangent_lengths(kind, start, goal);
      const double chosen = bending_cost(make_leg(kind, start, goal, lengths));
      const BruteForceMinimum brute = brute_force_tangents(kind, start, goal);
      const double excess = chosen - brute.cost;
      EXPECT_LE(excess, kCostAbsoluteTolerance + kCostRelativeTolerance * brute.cost)
          << label << ": best_tangent_lengths (" << lengths.start << ", " << lengths.end << ") m cost " << chosen
          << ", the scan finds " << brute.cost << " at (" << brute.lengths.start << ", " << brute.lengths.end << ") m";
      worst_excess = std::max(worst_excess, excess);
    }
  }
  RecordProperty("worst_cost_excess_vs_brute_force", format_value(worst_excess));
  std::cout << "tangent lengths vs brute force: worst cost excess " << worst_excess << "\n";
}

// The paper's y(x) cubic is itself a Hermite cubic, with tangent lengths |Δx|/|cos θ| at the ends; it is
// inside the searched family whenever those lengths are inside the range, so the chosen leg must not bend
// more. (The cubic's L·∫κ² ds is computed here from its own y(x) polynomial, not through make_leg.)
TEST(BestTangentLengths, HermiteNeverBendsMoreThanThePapersCubicInsideItsDomain) {
  std::mt19937_64 rng(kSeed + 5);
  // Up to 85°, so that some cubics have a tangent beyond the searched range and are left out.
  std::uniform_real_distribution<double> heading(deg_to_rad(-85.0), deg_to_rad(85.0));
  std::uniform_real_distribution<double> run(10.0, 150.0);
  std::uniform_real_distribution<double> slope(-0.8, 0.8);
  int compared = 0;
  int outside = 0;
  double worst_ratio = 0.0;
  for (int trial = 0; trial < 80; ++trial) {
    const double dx = run(rng);
    const Pose2 start{-20.0, 5.0, heading(rng)};
    const Pose2 goal{start.x + dx, start.y + slope(rng) * dx, heading(rng)};
    const double chord = std::hypot(goal.x - start.x, goal.y - start.y);
    const double cubic_start = dx / std::cos(start.heading);
    const double cubic_end = dx / std::cos(goal.heading);
    if (std::max(cubic_start, cubic_end) > kMaxTangentRatio * chord) {
      ++outside;
      continue;
    }
    const std::array<double, 4> a = solve_cubic_coefficients(start, goal);
    // L·∫κ² ds of y(x) by the trapezoidal rule in x on 200000 cells, with κ = y''/(1 + y'²)^1.5 and ds = √(1 + y'²) dx.
    constexpr int kCells = 200000;
    double energy = 0.0;
    double length = 0.0;
    for (int i = 0; i <= kCells; ++i) {
      const double x = start.x + dx * i / kCells;
      const double y1 = a[1] + 2.0 * a[2] * x + 3.0 * a[3] * x * x;
      const double y2 = 2.0 * a[2] + 6.0 * a[3] * x;
      const double ds = std::sqrt(1.0 + y1 * y1);
      const double kappa = y2 / (ds * ds * ds);
      const double weight = (i == 0 || i == kCells ? 0.5 : 1.0) * dx / kCells;
      energy += weight * kappa * kappa * ds;
      length += weight * ds;
    }
    const double cubic_cost = energy * length;
    const double hermite_cost =
        bending_cost(make_leg(PathKind::hermite, start, goal, best_tangent_lengths(PathKind::hermite, start, goal)));
    EXPECT_LE(hermite_cost, cubic_cost * (1.0 + 1e-6) + kCostAbsoluteTolerance)
        << describe(PathKind::hermite, start, goal);
    worst_ratio = std::max(worst_ratio, hermite_cost / cubic_cost);
    ++compared;
  }
  EXPECT_GE(compared, 40);
  EXPECT_GT(outside, 0);
  RecordProperty("worst_hermite_over_cubic_cost", format_value(worst_ratio));
  std::cout << compared << " pairs: the Hermite leg's L*int(k^2 ds) is at most " << worst_ratio << " x the cubic's\n";
}

TEST(BendingCost, IsUnchangedByScalingAndBoundedBelowByTheTurningSquared) {
  std::mt19937_64 rng(kSeed + 7);
  std::uniform_real_distribution<double> scale(0.01, 100.0);
  for (const auto& [kind, start, goal, lengths, leg] : random_legs(kSeed + 6, 3, 0.1, 3.0)) {
    const double k = scale(rng);
    const PolynomialSegment scaled =
        make_leg(kind, {k * start.x, k * start.y, start.heading}, {k * goal.x, k * goal.y, goal.heading},
                 {k * lengths.start, k * lengths.end});
    const double cost = bending_cost(leg);
    EXPECT_NEAR(bending_cost(scaled), cost, 1e-6 * cost) << describe(kind, start, goal) << " scaled by " << k;
    // Cauchy–Schwarz: L·∫κ² ds ≥ (∫|κ| ds)², the absolute turning measured on a fine grid.
    const double turning = total_turning(leg, true);
    EXPECT_GE(cost, turning * turning * (1.0 - 1e-3)) << describe(kind, start, goal);
  }
}

TEST(BendingEnergy, AgreesWithAFineIndependentQuadrature) {
  // ∫κ²|p'|du by the trapezoidal rule on 100000 cells, from the closed-form curvature of the leg. (A
  // near-cusp's spike is narrower than any fixed grid; the legs chosen here have none, as checked above.)
  const auto fine_energy = [](const PolynomialSegment& leg) {
    constexpr int kCells = 100000;
    double sum = 0.0;
    for (int i = 0; i <= kCells; ++i) {
      const double u = static_cast<double>(i) / kCells;
      const Eigen::Vector2d d1 = leg.derivative(u, 1);
      const Eigen::Vector2d d2 = leg.derivative(u, 2);
      const double speed = d1.norm();
      const double kappa = (d1.x() * d2.y() - d1.y() * d2.x()) / (speed * speed * speed);
      sum += (i == 0 || i == kCells ? 0.5 : 1.0) * kappa * kappa * speed;
    }
    return sum / kCells;
  };
  double worst = 0.0;
  const auto pairs = random_pose_pairs(kSeed + 4);
  for (const PathKind kind : kParametricKinds) {
    for (std::size_t i = 0; i < pairs.size(); i += 7) {
      const auto& [start, goal] = pairs[i];
      const PolynomialSegment leg = make_leg(kind, start, goal, best_tangent_lengths(kind, start, goal));
      const double reference = fine_energy(leg);
      const double relative = std::abs(bending_energy(leg) - reference) / reference;
      worst = std::max(worst, relative);
      EXPECT_LT(relative, 1e-3) << describe(kind, start, goal);
    }
  }
  std::cout << "bending_energy vs fine quadrature at the chosen tangent: worst relative error " << worst << "\n";
}

// ---------------------------------------------------------------------------------------------------
// Routes through waypoints.

struct Route {
  Pose2 start;
  std::vector<Waypoint> via;
  Pose2 goal;
};

Route example_route() {
  return {{0.0, 0.0, 0.0},
          {{30.0, 10.0, std::nullopt},
           {60.0, -5.0, deg_to_rad(45.0)},
           {80.0, 30.0, std::nullopt},
           {40.0, 50.0, std::nullopt}},
          {10.0, 40.0, deg_to_rad(-150.0)}};
}

std::vector<Route> random_routes(std::uint64_t seed, int count) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> coordinate(-80.0, 80.0);
  std::uniform_real_distribution<double> heading(-std::numbers::pi, std::numbers::pi);
  std::uniform_int_distribution<int> waypoints(1, 5);
  std::bernoulli_distribution has_heading(0.5);
  std::vector<Route> routes;
  for (int r = 0; r < count; ++r) {
    Route route{{coordinate(rng), coordinate(rng), heading(rng)}, {}, {}};
    Eigen::Vector2d last(route.start.x, route.start.y);
    const int n = waypoints(rng);
    for (int i = 0; i < n; ++i) {
      Waypoint w{coordinate(rng), coordinate(rng), std::nullopt};
      if ((Eigen::Vector2d(w.x, w.y) - last).norm() < 5.0) w.x += 10.0;
      if (has_heading(rng)) w.heading = heading(rng);
      last = {w.x, w.y};
      route.via.push_back(w);
    }
    route.goal = {coordinate(rng), coordinate(rng), heading(rng)};
    if ((Eigen::Vector2d(route.goal.x, route.goal.y) - last).norm() < 5.0) route.goal.x += 10.0;
    routes.push_back(route);
  }
  return routes;
}

void expect_route_properties(PathKind kind, const Route& route, const std::string& label) {
  const Path path = make_route(kind, route.start, route.via, route.goal);
  ASSERT_EQ(path.kind(), kind) << label;
  ASSERT_EQ(path.segment_count(), route.via.size() + 1) << label;
  std::vector<Eigen::Vector2d> points{position_of(route.start)};
  for (const Waypoint& w : route.via) points.emplace_back(w.x, w.y);
  points.push_back(position_of(route.goal));
  // The ends of the route are its start and goal poses.
  EXPECT_LT((path.evaluate(0.0).position - points.front()).norm(), kPositionTolerance) << label;
  EXPECT_LT((path.evaluate(path.parameter_end()).position - points.back()).norm(), kPositionTolerance) << label;
  EXPECT_LT(angle_difference(path.evaluate(0.0).heading(), route.start.heading), kHeadingTolerance) << label;
  EXPECT_LT(angle_difference(path.evaluate(path.parameter_end()).heading(), route.goal.heading), kHeadingTolerance)
      << label;
  for (std::size_t i = 0; i < route.via.size(); ++i) {
    const std::string at = label + " waypoint " + std::to_string(i);
    const PolynomialSegment& before = path.segments()[i];
    const PolynomialSegment& after = path.segments()[i + 1];
    // Passes through the waypoint, from both legs and through the global parameter.
    EXPECT_LT((before.derivative(1.0, 0) - points[i + 1]).norm(), kPositionTolerance) << at;
    EXPECT_LT((after.derivative(0.0, 0) - points[i + 1]).norm(), kPositionTolerance) << at;
    EXPECT_LT((path.evaluate(static_cast<double>(i + 1)).position - points[i + 1]).norm(), kPositionTolerance) << at;
    // Tangent direction continuous across the joint.
    const Eigen::Vector2d left = before.derivative(1.0, 1);
    const Eigen::Vector2d right = after.derivative(0.0, 1);
    const double heading_left = std::atan2(left.y(), left.x());
    const double heading_right = std::atan2(right.y(), right.x());
    EXPECT_LT(angle_difference(heading_left, heading_right), kHeadingTolerance) << at;
    // Also seen from positions on either side of the joint.
    EXPECT_LT(angle_difference(difference_heading(before, 1.0), difference_heading(after, 0.0)),
              2.0 * kDifferenceHeadingTolerance)
        << at;
    // The waypoint's heading, or the Catmull–Rom one along the chord from the previous to the next point.
    const Eigen::Vector2d chord = points[i + 2] - points[i];
    const double expected = route.via[i].heading.value_or(std::atan2(chord.y(), chord.x()));
    EXPECT_LT(angle_difference(heading_right, expected), kHeadingTolerance) << at;
    if (kind == PathKind::quintic) {
      // Curvature continuous across the joint, and zero there on both sides.
      const PathPoint end_before = point_of(before, 1.0);
      const PathPoint start_after = point_of(after, 0.0);
      EXPECT_LT(std::abs(end_before.curvature()), kCurvatureTolerance) << at;
      EXPECT_LT(std::abs(start_after.curvature()), kCurvatureTolerance) << at;
      // ... and just either side of it the curvature is close to zero, not jumping.
      EXPECT_LT(std::abs(path.evaluate(static_cast<double>(i + 1) - 1e-7).curvature() -
                         path.evaluate(static_cast<double>(i + 1) + 1e-7).curvature()),
                1e-5)
          << at;
    }
  }
  for (std::size_t i = 0; i < path.segment_count(); ++i) {
    const double chord = (points[i + 1] - points[i]).norm();
    EXPECT_GT(min_relative_speed(path.segments()[i], chord), 1e-3) << label << " leg " << i << " has a cusp";
  }
}

TEST(Route, PassesThroughEveryWaypointWithContinuousTangent) {
  for (const PathKind kind : kParametricKinds) {
    expect_route_properties(kind, example_route(), to_string(kind) + " example route");
    int index = 0;
    for (const Route& route : random_routes(kSeed + 5, 40)) {
      expect_route_properties(kind, route, to_string(kind) + " random route " + std::to_string(index++));
    }
  }
}

TEST(Route, WaypointWithoutHeadingGetsTheCatmullRomHeading) {
  // A symmetric case with a known answer: (0,0) → (10,10) → (20,0); the chord from the previous to the
  // next point runs along +x, so the heading at the apex is 0 whatever the other headings.
  for (const PathKind kind : kParametricKinds) {
    const Path path =
        make_route(kind, {0.0, 0.0, deg_to_rad(60.0)}, {{10.0, 10.0, std::nullopt}}, {20.0, 0.0, deg_to_rad(-60.0)});
    EXPECT_NEAR(path.evaluate(1.0).heading(), 0.0, kHeadingTolerance) << to_string(kind);
    // A given heading is kept instead.
    const Path given = make_route(kind, {0.0, 0.0, deg_to_rad(60.0)}, {{10.0, 10.0, deg_to_rad(20.0)}},
                                  {20.0, 0.0, deg_to_rad(-60.0)});
    EXPECT_NEAR(rad_to_deg(given.evaluate(1.0).heading()), 20.0, 1e-9) << to_string(kind);
  }
}

TEST(Route, ProfileRunsOverTheWholeRouteAndStopsOnlyAtItsEnd) {
  const Route route = example_route();
  for (const PathKind kind : kParametricKinds) {
    for (const TimeScaling scaling : {TimeScaling::none, TimeScaling::automatic}) {
      const std::string label = to_string(kind) + " time_scaling " + to_string(scaling);
      Scenario scenario = test_support::leg(route.start, route.goal, FormationShape::column, 1, 2.0);
      scenario.leader.waypoints = route.via;
      scenario.leader.path = kind;
      scenario.leader.time_scaling = scaling;
      scenario.sim.dt = 0.05;
      const Plan plan = plan_scenario(scenario);
      const Path& path = plan.path();
      ASSERT_EQ(path.segment_count(), route.via.size() + 1) << label;
      // The profile's length is the length of the whole route: a polyline through 20000 points per leg.
      double polyline = 0.0;
      for (const PolynomialSegment& leg : path.segments()) {
        for (int i = 1; i <= 20000; ++i)
          polyline += (leg.derivative(i / 20000.0, 0) - leg.derivative((i - 1) / 20000.0, 0)).norm();
      }
      EXPECT_NEAR(plan.profile().length(), polyline, 1e-6 * polyline) << label;
      // The leader moves at every joint's time and at every sample but the first and the last.
      const ArcLengthTable& arc = plan.leader.arc();
      for (std::size_t joint = 1; joint < path.segment_count(); ++joint) {
        const double s = arc.arc_length_at(static_cast<double>(joint));
        const double t = plan.profile().time_at(s);
        EXPECT_GT(t, 0.0) << label;
        EXPECT_LT(t, plan.profile().duration()) << label;
        EXPECT_GT(plan.profile().at(t).v, 0.05) << label << " joint " << joint;
        const ReferenceState state = plan.leader.state_at(t);
        EXPECT_LT((Eigen::Vector2d(state.x, state.y) - Eigen::Vector2d(route.via[joint - 1].x, route.via[joint - 1].y))
                      .norm(),
                  1e-6)
            << label << " joint " << joint;
      }
      const std::vector<ReferenceState> states = sample_plan(plan).at(0).states;
      ASSERT_GE(states.size(), 3U);
      EXPECT_EQ(states.front().v, 0.0) << label;
      EXPECT_NEAR(states.back().v, 0.0, 1e-12) << label;
      for (std::size_t k = 1; k + 1 < states.size(); ++k) {
        ASSERT_GT(states[k].v, 0.0) << label << " stops at t = " << states[k].t;
      }
      EXPECT_NEAR(states.back().t, plan.profile().duration(), 1e-12) << label;
      EXPECT_LT((Eigen::Vector2d(states.back().x, states.back().y) - position_of(route.goal)).norm(), 1e-9) << label;
      EXPECT_LT(angle_difference(states.back().heading, route.goal.heading), 1e-9) << label;
    }
  }
}

TEST(Route, ClosedRouteReturnsToItsStartPoseAndIsOneMotion) {
  // A loop: the goal is the start, reached through three waypoints without headings. The leader comes
  // back to where it started, heading as it started, stopping only there.
  for (const PathKind kind : kParametricKinds) {
    Scenario scenario;
    scenario.leader.start = {5.0, -3.0, deg_to_rad(15.0)};
    scenario.leader.waypoints = {{45.0, 5.0, std::nullopt}, {40.0, 40.0, std::nullopt}, {0.0, 35.0, std::nullopt}};
    scenario.leader.goal = scenario.leader.start;
    scenario.leader.path = kind;
    scenario.leader.time_scaling = TimeScaling::automatic;
    scenario.formation.shape = FormationShape::column;
    scenario.formation.count = 2;
    scenario.formation.spacing = 3.0;
    scenario.sim.dt = 0.05;
    const Plan plan = plan_scenario(scenario);
    for (const std::string& refusal : plan.refusals()) ADD_FAILURE() << to_string(kind) << ": " << refusal;
    const std::vector<ReferenceState> leader = sample_plan(plan).at(0).states;
    EXPECT_NEAR(leader.back().x, leader.front().x, 1e-9) << to_string(kind);
    EXPECT_NEAR(leader.back().y, leader.front().y, 1e-9) << to_string(kind);
    EXPECT_LT(angle_difference(leader.back().heading, leader.front().heading), 1e-9) << to_string(kind);
    // It turns once around, counter-clockwise: +360° of heading in all.
    double turned = 0.0;
    for (std::size_t k = 1; k < leader.size(); ++k) turned += wrap_angle(leader[k].heading - leader[k - 1].heading);
    EXPECT_NEAR(turned, 2.0 * std::numbers::pi, 1e-6) << to_string(kind);
    for (std::size_t k = 1; k + 1 < leader.size(); ++k)
      EXPECT_GT(leader[k].v, 0.0) << to_string(kind) << " t " << leader[k].t;
  }
  // Out and back through one waypoint without a heading: nothing to choose its heading from.
  expect_parameter_refusal(
      [&] {
        static_cast<void>(
            make_route(PathKind::hermite, {0.0, 0.0, 0.0}, {{30.0, 10.0, std::nullopt}}, {0.0, 0.0, 0.0}));
      },
      "leader.waypoints[0].heading_deg", "no heading can be chosen");
  // With one, it plans.
  EXPECT_EQ(make_route(PathKind::hermite, {0.0, 0.0, 0.0}, {{30.0, 10.0, std::numbers::pi / 2.0}}, {0.0, 0.0, 0.0})
                .segment_count(),
            2U);
  // Without waypoints the same start and goal leave the leader nowhere to go.
  Scenario nowhere;
  nowhere.leader.path = PathKind::hermite;
  nowhere.leader.goal = nowhere.leader.start;
  try {
    nowhere.validate();
    ADD_FAILURE() << "start == goal without waypoints was accepted";
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), "leader.goal");
    EXPECT_NE(std::string(error.what()).find("a closed route needs leader.waypoints"), std::string::npos)
        << error.what();
  }
}

TEST(Route, LegThatWouldReverseOnItsLineIsRefused) {
  // Both headings along the chord but not both toward the goal: every polynomial with these end
  // tangents lies on the line and has to stop and reverse on it, the heading flipping by 180° at once.
  const std::vector<std::pair<double, double>> reversing{{0.0, 180.0}, {180.0, 0.0}, {180.0, 180.0}};
  for (const PathKind kind : kParametricKinds) {
    for (const auto& [from, to] : reversing) {
      try {
        static_cast<void>(make_route(kind, {0.0, 0.0, deg_to_rad(from)}, {}, {30.0, 0.0, deg_to_rad(to)}));
        ADD_FAILURE() << to_string(kind) << " " << from << " -> " << to << " deg accepted";
      } catch (const ParameterError& error) {
        EXPECT_EQ(error.field(), "leader.goal");
        EXPECT_TRUE(std::string(error.what()).find("reverse") != std::string::npos) << error.what();
      }
    }
    // The same on a diagonal line, and for a waypoint's leg (the first leg ends at waypoint 0).
    EXPECT_THROW(
        static_cast<void>(make_route(kind, {1.0, 1.0, deg_to_rad(45.0)}, {}, {11.0, 11.0, deg_to_rad(-135.0)})),
        ParameterError);
    try {
      static_cast<void>(make_route(kind, {0.0, 0.0, std::numbers::pi}, {{10.0, 0.0, 0.0}}, {20.0, 10.0, 0.0}));
      ADD_FAILURE() << "a reversing first leg was accepted";
    } catch (const ParameterError& error) {
      EXPECT_EQ(error.field(), "leader.waypoints[0]") << error.what();
    }
    // Aligned along the chord is a straight line, and slightly off the line is a (tight) turn: both fine.
    EXPECT_NO_THROW(static_cast<void>(make_route(kind, {0.0, 0.0, 0.0}, {}, {30.0, 0.0, 0.0})));
    const Path near = make_route(kind, {0.0, 0.0, 0.0}, {}, {30.0, 0.0, deg_to_rad(170.0)});
    EXPECT_GT(min_relative_speed(near.segments()[0], 30.0), 1e-3);
  }
  // From a file: refused when loaded, at the goal's line.
  test_support::expect_scenario_error(
      "leader:\n"
      "  path: hermite\n"
      "  start: {x: 0.0, y: 0.0, heading_deg: 0.0}\n"
      "  goal: {x: 30.0, y: 0.0, heading_deg: 180.0}\n",
      "line.yaml", 4, "leader.goal");
}

TEST(Route, CoincidentPointsAreRefusedNamingTheKey) {
  const Pose2 start{0.0, 0.0, 0.0};
  const Pose2 goal{50.0, 0.0, 0.0};
  const auto field_of = [&](const std::vector<Waypoint>& via, const Pose2& to) -> std::string {
    try {
      static_cast<void>(make_route(PathKind::hermite, start, via, to));
    } catch (const ParameterError& error) {
      EXPECT_NE(std::string(error.what()).find("coincides"), std::string::npos) << error.what();
      return error.field();
    }
    return "(accepted)";
  };
  EXPECT_EQ(field_of({{0.0, 0.0, std::nullopt}}, goal), "leader.waypoints[0]");
  EXPECT_EQ(field_of({{20.0, 5.0, std::nullopt}, {20.0, 5.0, 1.0}}, goal), "leader.waypoints[1]");
  EXPECT_EQ(field_of({{20.0, 5.0, std::nullopt}, {50.0, 0.0, std::nullopt}}, goal), "leader.goal");
  // Through a scenario file: the message points at the file, the waypoint's line and its key.
  const std::string text =
      "leader:\n"
      "  path: quintic\n"
      "  waypoints:\n"
      "    - {x: 20.0, y: 5.0}\n"
      "    - {x: 20.0, y: 5.0}\n"
      "  goal: {x: 50.0, y: 0.0, heading_deg: 0.0}\n";
  try {
    static_cast<void>(plan_scenario(io::parse_scenario(text, "route.yaml")));
    FAIL() << "coincident waypoints were accepted";
  } catch (const io::ScenarioError& error) {
    EXPECT_EQ(error.key(), "leader.waypoints[1]") << error.what();
    EXPECT_EQ(error.line(), 5) << error.what();
    EXPECT_NE(std::string(error.what()).find("route.yaml:5: leader.waypoints[1]"), std::string::npos) << error.what();
  } catch (const ParameterError& error) {
    // Refused by the planner instead of the loader: still names the key.
    ADD_FAILURE() << "refused only by make_plan, not when the scenario is loaded: " << error.what();
  }
}

TEST(Route, CubicWithWaypointsIsRefusedNamingTheKey) {
  expect_parameter_refusal(
      [&] {
        static_cast<void>(make_route(PathKind::cubic, {0.0, 0.0, 0.0}, {{10.0, 1.0, std::nullopt}}, {20.0, 0.0, 0.0}));
      },
      "leader.path", "cubic");
  LeaderParams leader;
  leader.waypoints = {{50.0, 10.0, std::nullopt}};
  expect_parameter_refusal([&] { leader.validate(); }, "leader.waypoints", "cubic");
  test_support::expect_scenario_error(
      "leader:\n"
      "  path: cubic\n"
      "  waypoints:\n"
      "    - {x: 50.0, y: 10.0}\n",
      "cubic.yaml", 3, "leader.waypoints");
}

}  // namespace
}  // namespace formation
