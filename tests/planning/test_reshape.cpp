// Reshaping (planning/reshape.hpp and its use in plan.cpp): the smooth step's derivatives, the assignment
// against brute force over every permutation, transitions on seeded random shapes against brute-force
// pairwise distances over dense samples, the follower motion with a moving offset against finite
// differences of its position, a reshaping plan's references (a tree included) against finite differences,
// and the refusals.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/planning/plan.hpp"
#include "formation/planning/reshape.hpp"
#include "support/expect_parameter_error.hpp"
#include "support/seeded_trials.hpp"

namespace formation {
namespace {

using test_support::expect_parameter_error;
using test_support::expect_parameter_message;
using V = Eigen::Vector2d;

double total_cost(const std::vector<V>& from, const std::vector<V>& to, const std::vector<std::size_t>& place) {
  double cost = 0.0;
  for (std::size_t i = 0; i < from.size(); ++i) cost += (from[i] - to[place[i]]).squaredNorm();
  return cost;
}

// n points in a square of side `size`, every two at least `separation` apart (by rejection).
std::vector<V> spread_points(std::mt19937_64& rng, std::size_t n, double size, double separation) {
  std::uniform_real_distribution<double> coordinate(-size / 2.0, size / 2.0);
  std::vector<V> points;
  while (points.size() < n) {
    const V p(coordinate(rng), coordinate(rng));
    if (std::all_of(points.begin(), points.end(), [&](const V& q) { return (p - q).norm() >= separation; })) {
      points.push_back(p);
    }
  }
  return points;
}

double min_pair_distance_of(const std::vector<V>& points) {
  double least = INFINITY;
  for (std::size_t i = 0; i < points.size(); ++i) {
    for (std::size_t j = i + 1; j < points.size(); ++j) least = std::min(least, (points[i] - points[j]).norm());
  }
  return least;
}

TEST(Reshape, SmoothStepStartsAndEndsAtRestAndItsDerivativesAreExact) {
  for (const double tau : {0.0, 1.0}) {
    const SmoothStep q = smooth_step(tau);
    EXPECT_EQ(q.value, tau);
    EXPECT_EQ(q.rate, 0.0);
    EXPECT_EQ(q.accel, 0.0);
  }
  EXPECT_EQ(smooth_step(-1.0).value, 0.0);
  EXPECT_EQ(smooth_step(2.0).value, 1.0);
  const double h = 1e-5;
  for (double tau = 0.05; tau < 1.0; tau += 0.05) {
    EXPECT_NEAR(smooth_step(tau).rate, (smooth_step(tau + h).value - smooth_step(tau - h).value) / (2.0 * h), 1e-8);
    EXPECT_NEAR(smooth_step(tau).accel, (smooth_step(tau + h).rate - smooth_step(tau - h).rate) / (2.0 * h), 1e-7);
  }
}

// Two random shapes of n points and the assignment of the first's robots to the second's places.
struct RandomAssignment {
  std::vector<V> from;
  std::vector<V> places;
  std::vector<std::size_t> place;  ///< robot i goes to places[place[i]]

  RandomAssignment(std::mt19937_64& rng, std::size_t n, double size, double separation)
      : from(spread_points(rng, n, size, separation)),
        places(spread_points(rng, n, size, separation)),
        place(assign_places(from, places)) {}

  // The places in the robots' order.
  [[nodiscard]] std::vector<V> targets() const {
    std::vector<V> to(from.size());
    for (std::size_t i = 0; i < from.size(); ++i) to[i] = places[place[i]];
    return to;
  }
};

TEST(Reshape, AssignmentIsTheBruteForceOptimumOnSeededRandomShapes) {
  test_support::for_seeded_trials(21, 200, [&](std::mt19937_64& rng, int trial) {
    const std::size_t n = 1 + static_cast<std::size_t>(trial % 7);
    const RandomAssignment shapes(rng, n, 20.0, 0.5);
    const std::vector<V>& from = shapes.from;
    const std::vector<V>& to = shapes.places;
    const std::vector<std::size_t>& place = shapes.place;
    std::vector<std::size_t> sorted = place;
    std::sort(sorted.begin(), sorted.end());
    std::vector<std::size_t> permutation(n);
    std::iota(permutation.begin(), permutation.end(), 0U);
    ASSERT_EQ(sorted, permutation);  // a permutation
    double best = INFINITY;
    do {
      best = std::min(best, total_cost(from, to, permutation));
    } while (std::next_permutation(permutation.begin(), permutation.end()));
    EXPECT_NEAR(total_cost(from, to, place), best, 1e-9 * (1.0 + best)) << "trial " << trial;
  });
}

TEST(Reshape, LargeAssignmentsCannotBeImprovedBySwappingAnyPair) {
  std::mt19937_64 rng(5);
  const RandomAssignment shapes(rng, 60, 60.0, 1.0);
  const std::vector<V>& from = shapes.from;
  const std::vector<V>& to = shapes.places;
  const std::vector<std::size_t>& place = shapes.place;
  for (std::size_t i = 0; i < from.size(); ++i) {
    for (std::size_t j = i + 1; j < from.size(); ++j) {
      const double kept = (from[i] - to[place[i]]).squaredNorm() + (from[j] - to[place[j]]).squaredNorm();
      const double swapped = (from[i] - to[place[j]]).squaredNorm() + (from[j] - to[place[i]]).squaredNorm();
      EXPECT_LE(kept, swapped + 1e-9);
    }
  }
  EXPECT_THROW(static_cast<void>(assign_places(from, {V::Zero()})), std::invalid_argument);
}

// Dense samples of a transition under the smooth step against the closed form: the least distance of any
// pair is the closed form's, never below half the smaller separation times √2 (no two robots meet), and
// every pair keeps (a_i − a_j)·(b_i − b_j) ≥ 0.
TEST(Reshape, TransitionsKeepTheirClosedFormSeparationAndNeverCross) {
  test_support::for_seeded_trials(2021, 150, [&](std::mt19937_64& rng, int trial) {
    const std::size_t n = 2 + static_cast<std::size_t>(trial % 8);
    const RandomAssignment shapes(rng, n, 15.0, 1.0);
    const std::vector<V>& from = shapes.from;
    const std::vector<V> to = shapes.targets();
    const TransitionApproach closed = closest_during_transition(from, to);
    double sampled = INFINITY;
    constexpr int kSamples = 4000;
    for (int k = 0; k <= kSamples; ++k) {
      const double q = smooth_step(static_cast<double>(k) / kSamples).value;
      std::vector<V> now(n);
      for (std::size_t i = 0; i < n; ++i) now[i] = from[i] + q * (to[i] - from[i]);
      sampled = std::min(sampled, min_pair_distance_of(now));
    }
    EXPECT_GE(sampled, closed.distance_m - 1e-9) << "trial " << trial;
    EXPECT_LE(sampled, closed.distance_m + 0.05) << "trial " << trial;  // the samples' spacing along the move
    EXPECT_GE(closed.distance_m, std::min(min_pair_distance_of(from), min_pair_distance_of(to)) / std::sqrt(2.0) - 1e-9);
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) EXPECT_GE((from[i] - from[j]).dot(to[i] - to[j]), -1e-9);
    }
  });
}

TEST(Reshape, ScheduleFollowsTheSmoothStepBetweenItsMoves) {
  const OffsetSchedule schedule(V(-8.0, 5.0), {{10.0, 4.0, V(-8.0, 5.0), V(-5.0, 0.0)},
                                                {20.0, 4.0, V(-5.0, 0.0), V(-8.0, 5.0)}});
  EXPECT_EQ(schedule.at(0.0).offset, V(-8.0, 5.0));
  EXPECT_EQ(schedule.at(10.0).offset, V(-8.0, 5.0));
  EXPECT_EQ(schedule.at(14.0).offset, V(-5.0, 0.0));
  EXPECT_EQ(schedule.at(17.0).rate, V::Zero());
  EXPECT_EQ(schedule.at(30.0).offset, V(-8.0, 5.0));
  const double h = 1e-5;
  for (const double t : {10.5, 12.0, 13.9, 21.0, 23.0}) {
    const OffsetMotion m = schedule.at(t);
    EXPECT_LT((m.rate - (schedule.at(t + h).offset - schedule.at(t - h).offset) / (2.0 * h)).norm(), 1e-7);
    EXPECT_LT((m.accel - (schedule.at(t + h).rate - schedule.at(t - h).rate) / (2.0 * h)).norm(), 1e-6);
  }
  EXPECT_THROW(OffsetSchedule(V::Zero(), {{0.0, 1.0, V(1.0, 0.0), V::Zero()}}), std::invalid_argument);
  EXPECT_THROW(OffsetSchedule(V::Zero(), {{0.0, 0.0, V::Zero(), V(1.0, 0.0)}}), std::invalid_argument);
}

// A frame on a known trajectory and an offset moving in it: the point's velocity and acceleration by
// attached_point_motion against central differences of p_L(t) + R(θ(t))·o(t).
TEST(Reshape, MovingOffsetMotionMatchesFiniteDifferencesOfThePosition) {
  const auto frame_at = [](double t) {
    FrameMotion f;
    f.position = {t * t + 0.3 * t * t * t, std::sin(t)};
    f.velocity = {2.0 * t + 0.9 * t * t, std::cos(t)};
    f.acceleration = {2.0 + 1.8 * t, -std::sin(t)};
    f.heading = 0.4 * t + 0.1 * t * t;
    f.omega = 0.4 + 0.2 * t;
    f.alpha = 0.2;
    return f;
  };
  const auto offset_at = [](double t) {
    return OffsetMotion{{-5.0 + t * t, 2.0 * std::sin(2.0 * t)}, {2.0 * t, 4.0 * std::cos(2.0 * t)},
                        {2.0, -8.0 * std::sin(2.0 * t)}};
  };
  const auto position = [&](double t) {
    const FrameMotion f = frame_at(t);
    return follower_position(f.position, f.heading, offset_at(t).offset);
  };
  const double h = 1e-4;
  for (double t = 0.1; t < 3.0; t += 0.37) {
    const FrameMotion f = frame_at(t);
    const FrameMotion point = attached_point_motion(f, offset_at(t), heading_vector(f.heading));
    EXPECT_LT((point.position - position(t)).norm(), 1e-12);
    const V velocity = (position(t + h) - position(t - h)) / (2.0 * h);
    const V acceleration = (position(t + h) - 2.0 * position(t) + position(t - h)) / (h * h);
    EXPECT_LT((point.velocity - velocity).norm(), 1e-6 * (1.0 + velocity.norm())) << "t = " << t;
    EXPECT_LT((point.acceleration - acceleration).norm(), 1e-4 * (1.0 + acceleration.norm())) << "t = " << t;
  }
}

// The default scenario as a tree (left, right, and tail beside left) that narrows into a column and back.
PlanningParams reshaping_tree() {
  PlanningParams params;
  params.formation.shape = FormationShape::custom;
  const double half_sqrt3 = std::sqrt(3.0) / 2.0;
  params.formation.followers = {{"left", V(-10.0 * half_sqrt3, 5.0), "leader"},
                                {"right", V(-10.0 * half_sqrt3, -5.0), "leader"},
                                {"tail", V(0.0, 2.5), "left"}};
  params.formation.transitions = {{30.0, std::nullopt, {ShapeSpec::Kind::column, {}}},
                                  {70.0, std::nullopt, {ShapeSpec::Kind::formation, {}}}};
  return params;
}

// Every robot's exact reference while the offsets move: its velocity v·(cos θ, sin θ) against central
// differences of its planned positions, ω against the heading's, dv/dt against v's; PlanSampler agrees.
TEST(Reshape, ReshapingReferencesMatchFiniteDifferencesOfTheirPositions) {
  const Plan plan = make_plan(reshaping_tree());
  ASSERT_EQ(plan.transitions.size(), 2U);
  EXPECT_EQ(plan.transitions[0].shape, "column");
  EXPECT_EQ(plan.transitions[1].shape, "formation");
  EXPECT_NEAR(plan.transitions[0].at_s_m, 30.0, 1e-9);
  EXPECT_FALSE(plan.robots[1].schedule.constant());
  EXPECT_TRUE(plan.robots[3].schedule.constant());  // tail rides with left
  PlanSampler sampler(plan);
  const double h = 1e-4;
  for (const PlannedTransition& transition : plan.transitions) {
    for (double f = 0.05; f < 1.0; f += 0.15) {
      const double t = transition.start_s + f * (transition.end_s - transition.start_s);
      const std::vector<ReferenceState> all = sampler.at(t);
      for (std::size_t r = 1; r < plan.robots.size(); ++r) {
        const ReferenceState now = reference_at(plan, r, t);
        const ReferenceState before = reference_at(plan, r, t - h);
        const ReferenceState after = reference_at(plan, r, t + h);
        const V velocity = (V(after.x, after.y) - V(before.x, before.y)) / (2.0 * h);
        EXPECT_LT((now.v * heading_vector(now.heading) - velocity).norm(), 1e-5) << plan.robots[r].name << " " << t;
        EXPECT_NEAR(now.omega, wrap_angle(after.heading - before.heading) / (2.0 * h), 1e-4)
            << plan.robots[r].name << " " << t;
        EXPECT_NEAR(now.accel, (after.v - before.v) / (2.0 * h), 1e-4) << plan.robots[r].name << " " << t;
        EXPECT_NEAR(all[r].x, now.x, 1e-9);
        EXPECT_NEAR(all[r].v, now.v, 1e-9);
        EXPECT_NEAR(all[r].omega, now.omega, 1e-7);
      }
    }
  }
  // Between the transitions the column is rigid: left and right are on the leader's axis.
  const double middle = 0.5 * (plan.transitions[0].end_s + plan.transitions[1].start_s);
  const ReferenceState leader = reference_at(plan, 0, middle);
  for (const std::size_t r : {1U, 2U}) {
    const ReferenceState follower = reference_at(plan, r, middle);
    const V arm = V(follower.x - leader.x, follower.y - leader.y);
    EXPECT_NEAR(std::abs(heading_vector(leader.heading).x() * arm.y() - heading_vector(leader.heading).y() * arm.x()),
                0.0, 1e-6);
  }
  EXPECT_TRUE(plan.is_drivable()) << plan.refusals().front();
}

TEST(Reshape, RefusesTransitionsThatCannotBeDriven) {
  const auto plan_with = [](const std::function<void(PlanningParams&)>& change) {
    PlanningParams params = reshaping_tree();
    change(params);
    return [params] { static_cast<void>(make_plan(params)); };
  };
  expect_parameter_error(plan_with([](PlanningParams& p) { p.formation.transitions[1].at_s = 500.0; }),
                         "formation.transitions[1].at_s", "500 m", "beyond the end of the leader's path");
  expect_parameter_error(plan_with([](PlanningParams& p) { p.formation.transitions[1].at_s = 35.0; }),
                         "formation.transitions[1]", "before the one before it ends",
                         "formation.transition_time = 10 s");
  const double length = make_plan(reshaping_tree()).leader.arc().length();
  expect_parameter_error(plan_with([length](PlanningParams& p) { p.formation.transitions[1].at_s = length - 2.0; }),
                         "formation.transitions[1]", "after the leader arrives",
                         "changes only while the leader moves");
  expect_parameter_error(plan_with([](PlanningParams& p) { p.robot.min_separation = 4.6; }), "formation.transitions[0]",
                         "left and right would come within 4.47", "closer than robot.min_separation 4.6 m");
  expect_parameter_message(
      plan_with([](PlanningParams& p) {
        p.formation.transitions[0].shape = {ShapeSpec::Kind::listed, {V(-5.0, 0.0), V(-10.0, 0.0), V(-15.0, 0.0)}};
      }),
      "formation.transitions[0].shape", "3 places given for the leader's 2 followers; list one [x, y] for each");
  expect_parameter_message(plan_with([](PlanningParams& p) {
                             p.formation.transitions[0].at_s.reset();
                             p.formation.transitions[0].at_waypoint = 0;
                           }),
                           "formation.transitions[0].at_waypoint", "0 is not a waypoint: leader.waypoints has 0");
  expect_parameter_message(plan_with([](PlanningParams& p) { p.formation.transitions[0].at_waypoint = 0; }),
                           "formation.transitions[0]", "give at_s (m along the leader's path) or at_waypoint, one of them");
  expect_parameter_message(plan_with([](PlanningParams& p) { p.formation.reshape = ReshapeMode::automatic; }),
                           "formation.reshape",
                           "auto plans the transitions itself; give formation.transitions or reshape: auto, not both");
  expect_parameter_message(plan_with([](PlanningParams& p) { p.formation.narrow = {ShapeSpec::Kind::formation, {}}; }),
                           "formation.narrow", "must be column, line or a list of places");
  expect_parameter_message(plan_with([](PlanningParams& p) {
                             p.formation.shape = FormationShape::line;
                             p.formation.count = 300;
                           }),
                           "formation.transitions",
                           "a formation that changes shape may have at most 256 followers of the leader; it has 300");
}

// reshape: auto on a corridor narrower than the triangle: a column in place across the walls, the triangle
// before and after, and every robot clear of both walls at every sample.
TEST(Reshape, AutoNarrowsTheFormationThroughACorridor) {
  PlanningParams params;
  params.leader.path = PathKind::hermite;
  params.leader.start = {0.0, 0.0, 0.0};
  params.leader.waypoints = {{57.5, 0.0, 0.0}};
  params.leader.goal = {125.0, 0.0, 0.0};
  params.robot.clearance = 0.3;
  params.formation.reshape = ReshapeMode::automatic;
  params.obstacles.obstacles = {Obstacle::polygon({V(40.0, 3.0), V(75.0, 3.0), V(75.0, 12.0), V(40.0, 12.0)}),
                                Obstacle::polygon({V(40.0, -12.0), V(75.0, -12.0), V(75.0, -3.0), V(40.0, -3.0)})};
  const Plan plan = make_plan(params);
  ASSERT_EQ(plan.transitions.size(), 2U);
  EXPECT_EQ(plan.transitions[0].shape, "column");
  EXPECT_EQ(plan.transitions[1].shape, "formation");
  EXPECT_TRUE(plan.is_drivable()) << plan.refusals().front();
  double least = INFINITY;
  PlanSampler sampler(plan);
  for (std::size_t k = 0; k < plan.times.size(); ++k) {
    for (const ReferenceState& state : sampler.at(plan.times[k])) {
      for (const Obstacle& wall : params.obstacles.obstacles) {
        least = std::min(least, polygon_signed_distance(wall.vertices, {state.x, state.y}));
      }
    }
  }
  EXPECT_GE(least, params.robot.radius + params.robot.clearance);
  // Without reshaping the triangle clips the walls and the plan is refused.
  params.formation.reshape = ReshapeMode::off;
  EXPECT_FALSE(make_plan(params).is_drivable());
}

}  // namespace
}  // namespace formation
