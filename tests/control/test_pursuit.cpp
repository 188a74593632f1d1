// Pure pursuit and regulated pure pursuit (pursuit.hpp): the curvature's closed form, the steady state on
// a circle, Nav2's regulations at and around their thresholds, rotate to heading, the along-track timing,
// the path geometry against brute force, and the keys' refusals.

#include "formation/control/pursuit.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "formation/control/agent_params.hpp"
#include "formation/core/angles.hpp"
#include "support/expect_parameter_error.hpp"

namespace formation {
namespace {

constexpr std::uint64_t kSeed = 20261224;
constexpr int kRandomCases = 200;
constexpr double kRoundoff = 1e-12;

using test_support::expect_parameter_message;

// The points of a circle of radius r about the origin, counter-clockwise from angle `from` over `span`.
std::vector<Eigen::Vector2d> arc_points(double r, double from, double span, int points) {
  std::vector<Eigen::Vector2d> path;
  for (int k = 0; k < points; ++k) {
    const double a = from + span * k / (points - 1);
    path.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return path;
}

TEST(PursuitCurvature, PointAtDistanceLAndAngleAlphaGivesTwoSinAlphaOverL) {
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> length(0.05, 20.0);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
  for (int i = 0; i < kRandomCases; ++i) {
    const double L = length(rng);
    const double a = angle(rng);
    const double kappa = pursuit_curvature({L * std::cos(a), L * std::sin(a)});
    EXPECT_NEAR(kappa, 2.0 * std::sin(a) / L, 1e-12 * (1.0 + std::abs(kappa)));
  }
  EXPECT_EQ(pursuit_curvature({0.0, 0.0}), 0.0);
  EXPECT_EQ(pursuit_curvature({3.0, 0.0}), 0.0);
}

// The steady state on a circle: a robot on the circle, heading along it, sees every other point of the
// circle at the tangent–chord angle α with L = 2·R·sin α, so the arc through it is the circle itself,
// whatever the look-ahead: the fixed point has no radial offset.
TEST(PursuitCurvature, OnACircleEveryPointOfTheCircleGivesItsCurvature) {
  std::mt19937_64 rng(kSeed + 1);
  std::uniform_real_distribution<double> radius(0.5, 50.0);
  std::uniform_real_distribution<double> fraction(0.01, 0.99);
  for (int i = 0; i < kRandomCases; ++i) {
    const double R = radius(rng);
    const double ahead = 2.0 * std::numbers::pi * fraction(rng);  // angle about the centre
    // The robot at (R, 0) heading +y: its frame's x is world +y, its y (left) is world −x.
    const Eigen::Vector2d p(R * std::cos(ahead), R * std::sin(ahead));
    const Eigen::Vector2d local(p.y(), R - p.x());
    EXPECT_NEAR(pursuit_curvature(local), 1.0 / R, 1e-12 / R);
  }
}

// The closed loop on a circle of radius R drawn as a regular polygon of N sides: started 1 m outside, the
// kinematic robot converges to the polygon, so to within its sagitta R·(1 − cos(π/N)) inside the circle.
TEST(PursuitClosedLoop, ConvergesToTheCircleWithinThePolygonsSagitta) {
  constexpr double R = 8.0;
  constexpr int N = 1440;
  constexpr double dt = 0.01;
  const double sagitta = R * (1.0 - std::cos(std::numbers::pi / N));
  for (const TrackingLaw law : {TrackingLaw::pure_pursuit, TrackingLaw::regulated_pure_pursuit}) {
    PursuitParams params;
    params.along_track_gain = 0.0;  // the speed stays the reference's: geometry alone
    params.regulated_linear_scaling_min_radius = 0.0;
    Pose2 pose{R + 1.0, 0.0, std::numbers::pi / 2};
    double worst = 0.0;
    for (int k = 0; k < 6000; ++k) {
      // The polygon's vertices from a quarter turn behind the robot to half a turn ahead of it.
      const double at = std::atan2(pose.y, pose.x);
      const double first = std::floor((at - std::numbers::pi / 2) / (2 * std::numbers::pi / N));
      std::vector<Eigen::Vector2d> path;
      for (int j = 0; j <= 3 * N / 4; ++j) {
        const double a = (first + j) * 2 * std::numbers::pi / N;
        path.emplace_back(R * std::cos(a), R * std::sin(a));
      }
      PursuitInput input;
      input.path = path;
      input.now = N / 4;
      input.reference_speed = 1.0;
      input.speed = 1.0;
      const VelocityCommand c = pursuit_control(law, params, pose, input).command;
      // The exact arc of (v, ω) over dt.
      const double phi = c.omega * dt;
      const double chord = c.v * dt * sinc(phi / 2);
      pose = {pose.x + chord * std::cos(pose.heading + phi / 2), pose.y + chord * std::sin(pose.heading + phi / 2),
              wrap_angle(pose.heading + phi)};
      if (k >= 4000) worst = std::max(worst, std::abs(std::hypot(pose.x, pose.y) - (R - sagitta / 2)));
    }
    EXPECT_LE(worst, sagitta / 2 + 1e-6) << to_string(law);
  }
}

TEST(PursuitLookahead, ScalesWithSpeedWithinItsLimits) {
  const PursuitParams params;
  std::mt19937_64 rng(kSeed + 2);
  std::uniform_real_distribution<double> speed(-3.0, 3.0);
  for (int i = 0; i < kRandomCases; ++i) {
    const double v = speed(rng);
    const double expected =
        std::min(params.max_lookahead_dist, std::max(params.min_lookahead_dist, std::abs(v) * params.lookahead_time));
    EXPECT_DOUBLE_EQ(lookahead_distance(v, params), expected);
  }
  EXPECT_DOUBLE_EQ(lookahead_distance(0.0, params), 0.6);
  EXPECT_DOUBLE_EQ(lookahead_distance(1.0, params), 1.5);
  EXPECT_DOUBLE_EQ(lookahead_distance(5.0, params), 1.8);
}

TEST(RegulatedSpeed, IsTheSpeedAtTheThresholdRadiusAndScalesBelowIt) {
  constexpr double r_min = 1.8;
  constexpr double v_min = 0.5;
  // At the threshold: Nav2's v·(1 − |r − r_min|/r_min) is v itself, from either side.
  EXPECT_DOUBLE_EQ(curvature_regulated_speed(1.2, 1.0 / r_min, r_min, v_min), 1.2);
  EXPECT_DOUBLE_EQ(curvature_regulated_speed(1.2, -1.0 / r_min, r_min, v_min), 1.2);
  std::mt19937_64 rng(kSeed + 3);
  std::uniform_real_distribution<double> radius(0.05, 2 * r_min);
  std::uniform_real_distribution<double> speed(0.0, 2.0);
  for (int i = 0; i < kRandomCases; ++i) {
    const double r = radius(rng);
    const double v = speed(rng);
    const double nav2 = r < r_min ? v * (1.0 - std::abs(r - r_min) / r_min) : v;
    const double expected = r < r_min ? std::min(v, std::max(nav2, v_min)) : v;
    EXPECT_NEAR(curvature_regulated_speed(v, 1.0 / r, r_min, v_min), expected, kRoundoff);
  }
  EXPECT_DOUBLE_EQ(curvature_regulated_speed(1.0, 0.0, r_min, v_min), 1.0);  // straight
  EXPECT_DOUBLE_EQ(curvature_regulated_speed(1.0, 100.0, 0.0, v_min), 1.0);  // off
}

TEST(RegulatedSpeed, ApproachScalesWithTheDistanceToTheGoal) {
  EXPECT_DOUBLE_EQ(approach_scaled_speed(1.0, 1.2, 1.2, 0.1), 1.0);
  EXPECT_DOUBLE_EQ(approach_scaled_speed(1.0, 0.6, 1.2, 0.1), 0.5);
  EXPECT_DOUBLE_EQ(approach_scaled_speed(1.0, 0.01, 1.2, 0.1), 0.1);    // the floor
  EXPECT_DOUBLE_EQ(approach_scaled_speed(0.05, 0.01, 1.2, 0.1), 0.05);  // never faster than asked
  EXPECT_DOUBLE_EQ(approach_scaled_speed(1.0, 0.01, 0.0, 0.1), 1.0);    // off
}

TEST(RotateToHeading, TurnsInPlaceAboveTheAngleOnly) {
  PursuitParams params;
  const double limit = params.rotate_to_heading_min_angle;
  EXPECT_FALSE(rotate_to_heading(limit, params));
  EXPECT_FALSE(rotate_to_heading(-limit, params));
  const std::optional<VelocityCommand> left = rotate_to_heading(limit + 1e-9, params);
  ASSERT_TRUE(left);
  EXPECT_EQ(left->v, 0.0);
  EXPECT_EQ(left->omega, params.rotate_to_heading_angular_vel);
  const std::optional<VelocityCommand> right = rotate_to_heading(-2.0, params);
  ASSERT_TRUE(right);
  EXPECT_EQ(right->omega, -params.rotate_to_heading_angular_vel);
  params.use_rotate_to_heading = false;
  EXPECT_FALSE(rotate_to_heading(3.0, params));
}

// A straight reference along +x; the robot at `pose`, its reference point at x = now_x.
PursuitInput straight(std::vector<Eigen::Vector2d>& path, double now_x, double v) {
  path.clear();
  for (int k = -20; k <= 40; ++k) path.emplace_back(now_x + 0.1 * k, 0.0);
  PursuitInput input;
  input.path = path;
  input.now = 20;
  input.reference_speed = v;
  input.speed = v;
  return input;
}

TEST(PursuitControl, RegulatedTurnsInPlaceTowardALookaheadPointBehind) {
  std::vector<Eigen::Vector2d> path;
  const PursuitInput input = straight(path, 5.0, 1.0);
  // Facing −x at the reference point: the look-ahead point is behind, 180° off the heading.
  const PursuitOutput out =
      pursuit_control(TrackingLaw::regulated_pure_pursuit, {}, {5.0, 0.01, std::numbers::pi}, input);
  EXPECT_TRUE(out.rotating);
  EXPECT_EQ(out.command.v, 0.0);
  EXPECT_NEAR(std::abs(out.command.omega), 1.8, kRoundoff);
  // 40° off (below 45°): it drives along the arc instead.
  const PursuitOutput arc = pursuit_control(TrackingLaw::regulated_pure_pursuit, {},
                                            {5.0 - 1.0, 0.0, deg_to_rad(-40.0)}, straight(path, 5.0 - 1.0, 1.0));
  EXPECT_FALSE(arc.rotating);
  EXPECT_GT(arc.command.v, 0.0);
  // Plain pure pursuit never turns in place.
  EXPECT_FALSE(pursuit_control(TrackingLaw::pure_pursuit, {}, {5.0, 0.01, std::numbers::pi}, input).rotating);
}

// Along-track timing: on the path, heading along it, the speed is v_ref + k·e with e how far the robot is
// behind its reference point (negative ahead), and never negative.
TEST(PursuitControl, SpeedKeepsTheRobotOnSchedule) {
  std::mt19937_64 rng(kSeed + 4);
  std::uniform_real_distribution<double> behind(-1.5, 1.9);
  std::uniform_real_distribution<double> speed(0.0, 1.5);
  PursuitParams params;
  params.regulated_linear_scaling_min_radius = 0.0;
  std::vector<Eigen::Vector2d> path;
  for (int i = 0; i < kRandomCases; ++i) {
    const double e = behind(rng);
    const double v = speed(rng);
    const PursuitInput input = straight(path, 3.0, v);
    for (const TrackingLaw law : {TrackingLaw::pure_pursuit, TrackingLaw::regulated_pure_pursuit}) {
      const PursuitOutput out = pursuit_control(law, params, {3.0 - e, 0.0, 0.0}, input);
      EXPECT_NEAR(out.along_error, e, 1e-9);
      EXPECT_NEAR(out.command.v, std::max(0.0, v + params.along_track_gain * e), 1e-9);
      EXPECT_NEAR(out.command.omega, 0.0, 1e-12);
    }
  }
}

TEST(PursuitControl, StopsAtTheGoalOnceTheReferenceHasEnded) {
  std::vector<Eigen::Vector2d> path(30, Eigen::Vector2d(10.0, 2.0));
  for (int k = 0; k < 10; ++k) path[k] = {9.0 + 0.1 * k, 2.0};
  PursuitInput input;
  input.path = path;
  input.now = 29;
  input.ends_at_goal = true;
  input.reference_ended = true;
  const PursuitOutput held = pursuit_control(TrackingLaw::regulated_pure_pursuit, {}, {9.97, 2.02, 0.3}, input);
  EXPECT_EQ(held.command.v, 0.0);
  EXPECT_EQ(held.command.omega, 0.0);
  // Farther than goal_dist_tol it still drives there, slowed by the approach scaling.
  const PursuitOutput driven = pursuit_control(TrackingLaw::regulated_pure_pursuit, {}, {9.5, 2.0, 0.0}, input);
  EXPECT_NEAR(driven.command.v, approach_scaled_speed(0.5, 0.5, 1.2, 0.1), 1e-9);
  EXPECT_NEAR(driven.lookahead.x(), 10.0, kRoundoff);
}

TEST(PursuitPath, ClosestPointAndLookaheadAgainstBruteForce) {
  std::mt19937_64 rng(kSeed + 5);
  std::uniform_real_distribution<double> offset(-3.0, 3.0);
  std::uniform_real_distribution<double> distance(0.3, 4.0);
  const std::vector<Eigen::Vector2d> path = arc_points(6.0, -1.0, 2.5, 40);
  for (int i = 0; i < kRandomCases; ++i) {
    const Eigen::Vector2d p(6.0 + offset(rng), 3.0 + offset(rng));
    const PathProjection nearest = closest_point(path, p);
    // Brute force: every segment sampled finely.
    double best = 1e300;
    for (std::size_t k = 0; k + 1 < path.size(); ++k) {
      for (int j = 0; j <= 2000; ++j)
        best = std::min(best, (path[k] + (path[k + 1] - path[k]) * (j / 2000.0) - p).norm());
    }
    EXPECT_NEAR((nearest.point - p).norm(), best, 1e-3);
    EXPECT_NEAR(
        (path[nearest.index] + nearest.fraction * (path[nearest.index + 1] - path[nearest.index]) - nearest.point)
            .norm(),
        0.0, 1e-12);
    const double L = distance(rng);
    const Eigen::Vector2d look = lookahead_point(path, nearest, p, L);
    const double to_end = remaining_length(path, nearest);
    if ((path.back() - p).norm() > L && (nearest.point - p).norm() < L) {
      EXPECT_NEAR((look - p).norm(), L, 1e-9);
    }
    // Behind plus ahead is the whole length, each segment's length summed independently.
    double total = 0.0;
    for (std::size_t k = 0; k + 1 < path.size(); ++k) total += (path[k + 1] - path[k]).norm();
    EXPECT_NEAR(to_end - along_path(path, nearest, 0), total, 1e-9);
    EXPECT_NEAR(along_path(path, {0, 0.0, path[0]}, path.size() - 1), total, 1e-9);
  }
}

TEST(PursuitParams, RefusesLimitsOutOfOrderAndOutOfRange) {
  ControlParams control;
  control.pursuit.min_lookahead_dist = 2.0;
  expect_parameter_message([&] { control.validate(); }, "control.pursuit.max_lookahead_dist",
                           "1.8 m must be at least min_lookahead_dist (2 m)");
  control = {};
  control.pursuit.lookahead_time = 0.0;
  expect_parameter_message([&] { control.validate(); }, "control.pursuit.lookahead_time", "0 must be greater than 0");
  control = {};
  control.pursuit.rotate_to_heading_min_angle = 4.0;
  expect_parameter_message([&] { control.validate(); }, "control.pursuit.rotate_to_heading_min_angle",
                           "4 rad must be at most 3.15 rad");
  EXPECT_EQ(to_string(TrackingLaw::regulated_pure_pursuit), "regulated_pure_pursuit");
}

}  // namespace
}  // namespace formation
