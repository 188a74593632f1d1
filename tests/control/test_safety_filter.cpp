#include "formation/control/safety_filter.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "formation/control/tracking.hpp"
#include "support/expect_parameter_error.hpp"
#include "support/seeded_trials.hpp"

namespace formation {
namespace {

using test_support::expect_parameter_refusal;

bool keeps_all(const Eigen::Vector2d& u, const std::vector<LinearConstraint>& cs, double tol) {
  for (const LinearConstraint& c : cs) {
    if (c.a.dot(u) > c.b + tol * std::max(1.0, c.a.norm())) return false;
  }
  return true;
}

// The optimum of a 2-D projection onto a polygon is the target itself, its projection onto one
// constraint's line, or a vertex of two lines: check them all.
std::optional<Eigen::Vector2d> brute_force(const Eigen::Vector2d& target, const std::vector<LinearConstraint>& cs) {
  std::vector<Eigen::Vector2d> candidates{target};
  for (const LinearConstraint& c : cs)
    candidates.push_back(target - c.a * ((c.a.dot(target) - c.b) / c.a.squaredNorm()));
  for (std::size_t i = 0; i < cs.size(); ++i) {
    for (std::size_t j = i + 1; j < cs.size(); ++j) {
      Eigen::Matrix2d m;
      m << cs[i].a.transpose(), cs[j].a.transpose();
      if (std::abs(m.determinant()) < 1e-12) continue;
      candidates.push_back(m.inverse() * Eigen::Vector2d(cs[i].b, cs[j].b));
    }
  }
  std::optional<Eigen::Vector2d> best;
  for (const Eigen::Vector2d& u : candidates) {
    if (keeps_all(u, cs, 1e-7) && (!best || (u - target).norm() < (*best - target).norm())) best = u;
  }
  return best;
}

TEST(SafetyFilter, ClosestFeasibleEqualsTheBruteForceOptimum) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> coordinate(-3.0, 3.0);
  std::uniform_int_distribution<int> how_many(0, 12);
  int infeasible = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::vector<LinearConstraint> cs;
    const int m = how_many(rng);
    for (int k = 0; k < m; ++k) {
      const Eigen::Vector2d a(coordinate(rng), coordinate(rng));
      if (a.norm() < 1e-3) continue;
      cs.push_back({a, coordinate(rng)});
    }
    const Eigen::Vector2d target(coordinate(rng), coordinate(rng));
    const std::optional<Eigen::Vector2d> solved = closest_feasible(target, cs);
    const std::optional<Eigen::Vector2d> expected = brute_force(target, cs);
    ASSERT_EQ(solved.has_value(), expected.has_value()) << "trial " << trial;
    if (!solved) {
      ++infeasible;
      continue;
    }
    EXPECT_TRUE(keeps_all(*solved, cs, 1e-7)) << "trial " << trial;
    EXPECT_NEAR((*solved - target).norm(), (*expected - target).norm(), 1e-7) << "trial " << trial;
  }
  EXPECT_GT(infeasible, 100) << "the random sets include infeasible ones";
}

TEST(SafetyFilter, ClosestFeasibleRefusesNonFiniteInput) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(closest_feasible({nan, 0.0}, {}));
  const std::vector<LinearConstraint> cs{{{1.0, nan}, 0.0}};
  EXPECT_FALSE(closest_feasible({1.0, 0.0}, cs));
}

NeighborState neighbor_at(double x, double y, double heading = 0.0, double v = 0.0) {
  return {0.0, {x, y, heading}, v, 0.0, 0.0};
}

TEST(SafetyFilter, ASafeCommandIsReturnedBitForBit) {
  SafetyParams params;
  const SafetySelf self{{0.0, 0.0, 0.0}, 0.0, 0.3, 0.5, 2.5};
  const VelocityCommand nominal{0.7, 0.123456789};
  // A neighbour beside it, moving alongside: the barrier does not shrink.
  const std::vector<NeighborState> neighbors{neighbor_at(0.0, 2.0, 0.0, 0.7)};
  const SafetyOutcome out = safety_filter(self, nominal, neighbors, params);
  EXPECT_EQ(out.action, SafetyAction::none);
  EXPECT_EQ(out.command.v, nominal.v);
  EXPECT_EQ(out.command.omega, nominal.omega);
}

TEST(SafetyFilter, DrivingIntoAStoppedNeighbourIsSlowedToTheBarrier) {
  SafetyParams params;
  const SafetySelf self{{0.0, 0.0, 0.0}, 0.0, 0.3, 0.5, 2.5};
  const std::vector<NeighborState> neighbors{neighbor_at(1.0, 0.0)};
  const SafetyOutcome out = safety_filter(self, {2.0, 0.0}, neighbors, params);
  ASSERT_EQ(out.action, SafetyAction::adjusted);
  // Head-on, the point's velocity is along x: ḣ = 2·d·ṗ ≥ −γh gives v ≤ γh / (2|d|).
  const double reach = 2 * 0.3 + params.margin + 2 * params.lookahead;
  const double d = 1.0;
  EXPECT_NEAR(out.command.v, params.gain * (d * d - reach * reach) / (2 * d), 1e-12);
  EXPECT_NEAR(out.command.omega, 0.0, 1e-12);
}

// Integrating the filtered unicycle among random stopped neighbours never brings the robot within
// its safety distance of any of them (the barrier's forward invariance, checked by brute force).
TEST(SafetyFilter, RandomNeighbourhoodsAreNeverEntered) {
  SafetyParams params;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> place(-4.0, 4.0);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
  const double reach = 2 * 0.3 + params.margin;  // between the axles: the filter keeps the points 2·l further
  int adjusted = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<NeighborState> neighbors;
    Pose2 pose{0.0, 0.0, angle(rng)};
    for (int k = 0; k < 8; ++k) {
      const NeighborState n = neighbor_at(place(rng), place(rng), angle(rng));
      if (std::hypot(n.pose.x, n.pose.y) > reach + 2 * params.lookahead + 0.05) neighbors.push_back(n);
    }
    const Eigen::Vector2d goal(place(rng) * 2, place(rng) * 2);
    const double dt = 0.01;
    for (int step = 0; step < 800; ++step) {
      const double bearing = std::atan2(goal.y() - pose.y, goal.x() - pose.x);
      const double error = std::remainder(bearing - pose.heading, 2 * std::numbers::pi);
      const VelocityCommand nominal{1.5 * std::cos(error), 3.0 * error};
      const SafetyOutcome out = safety_filter({pose, 0.0, 0.3, 0.5, 2.5}, nominal, neighbors, params);
      ASSERT_TRUE(std::isfinite(out.command.v) && std::isfinite(out.command.omega));
      adjusted += out.action == SafetyAction::adjusted;
      const ArcStep next =
          unicycle_arc_step(Eigen::Vector3d(pose.x, pose.y, pose.heading), out.command.v, out.command.omega, dt);
      pose = {next.pose.x(), next.pose.y(), next.pose.z()};
      for (const NeighborState& n : neighbors) {
        ASSERT_GE(std::hypot(pose.x - n.pose.x, pose.y - n.pose.y), reach - 1e-3)
            << "trial " << trial << " step " << step;
      }
    }
  }
  EXPECT_GT(adjusted, 1000) << "the filter had work to do";
}

// keep_nearest against sorting every candidate by (distance, id): the simulator and the DDS nodes hand a
// robot the same neighbours in the same order.
TEST(SafetyFilter, KeepNearestIsTheNearestWithinTheRadiusInIdOrder) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> distance(0.0, 4.0);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<HeardFrom> heard;
    const auto count = static_cast<std::size_t>(rng() % 80);
    for (std::size_t id = 0; id < count; ++id) {
      // Some ties, at a radius and between two ids.
      const double d = trial % 3 == 0 ? std::round(distance(rng) * 4.0) / 4.0 : distance(rng);
      heard.push_back({static_cast<std::size_t>(rng() % 1000) * 100 + id, d});
    }
    std::vector<HeardFrom> expected = heard;
    std::erase_if(expected, [](const HeardFrom& h) { return h.distance > 3.0; });
    std::sort(expected.begin(), expected.end(), [](const HeardFrom& a, const HeardFrom& b) {
      return a.distance < b.distance || (a.distance == b.distance && a.id < b.id);
    });
    if (expected.size() > kMaxSafetyNeighbors) expected.resize(kMaxSafetyNeighbors);
    std::sort(expected.begin(), expected.end(), [](const HeardFrom& a, const HeardFrom& b) { return a.id < b.id; });
    keep_nearest(heard, 3.0);
    ASSERT_EQ(heard.size(), expected.size());
    for (std::size_t i = 0; i < heard.size(); ++i) {
      EXPECT_EQ(heard[i].id, expected[i].id);
      EXPECT_EQ(heard[i].distance, expected[i].distance);
    }
  }
  std::vector<HeardFrom> nan{{1, std::numeric_limits<double>::quiet_NaN()}, {2, 1.0}};
  keep_nearest(nan, 3.0);
  ASSERT_EQ(nan.size(), 1U) << "a distance that is not a number is not within the radius";
  EXPECT_EQ(nan[0].id, 2U);
}

TEST(SafetyFilter, ANeighbourOlderThanTheHorizonIsAStoppedObstacle) {
  const NeighborState moving{1.0, {0.0, 0.0, 0.0}, 1.0, 0.0, 0.05};
  const NeighborState soon = extrapolate_neighbor(moving, 1.2, 0.5);
  EXPECT_NEAR(soon.pose.x, 0.2, 1e-12);
  EXPECT_EQ(soon.v, 1.0);
  const NeighborState late = extrapolate_neighbor(moving, 3.0, 0.5);
  EXPECT_NEAR(late.pose.x, 0.5, 1e-12);
  EXPECT_EQ(late.v, 0.0);
  EXPECT_EQ(late.omega, 0.0);
}

// The extrapolation is unicycle_arc_step's pose to the bit, at turn rates on both sides of sinc's series.
TEST(SafetyFilter, AnExtrapolatedNeighbourIsTheArcStepsPoseToTheBit) {
  test_support::for_seeded_trials(29, 2000, [](std::mt19937_64& rng, int trial) {
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const double omega = (trial % 2 == 0 ? 1e-3 : 20.0) * (2.0 * unit(rng) - 1.0);
    const NeighborState heard{unit(rng),
                              {200.0 * unit(rng) - 100.0, 200.0 * unit(rng) - 100.0, 7.0 * unit(rng) - 3.5},
                              5.0 * unit(rng) - 2.5,
                              omega,
                              0.1};
    const double t = heard.t + 0.4 * unit(rng);
    const NeighborState out = extrapolate_neighbor(heard, t, 0.3);
    const double age = std::min(t - heard.t, 0.3);
    const ArcStep step =
        unicycle_arc_step(Eigen::Vector3d(heard.pose.x, heard.pose.y, heard.pose.heading), heard.v, heard.omega, age);
    ASSERT_EQ(out.pose.x, step.pose.x());
    ASSERT_EQ(out.pose.y, step.pose.y());
    ASSERT_EQ(out.pose.heading, step.pose.z());
  });
}

/// A trial's draws in the keeps_clear_of properties: uniform in [lo, hi), and headings.
struct Draws {
  std::mt19937_64& rng;
  double between(double lo, double hi) {
    return lo + (hi - lo) * std::uniform_real_distribution<double>(0.0, 1.0)(rng);
  }
  double angle() { return std::uniform_real_distribution<double>(-std::numbers::pi, std::numbers::pi)(rng); }
};
/// The extrapolation horizon of the keeps_clear_of properties (s): two periods of 10 Hz ranging.
constexpr double kHorizon = 0.2;

// A robot of the slack properties, its nominal command, the time and the bearing of its neighbour.
struct SlackTrial {
  SafetySelf self;
  VelocityCommand nominal;
  double t;
  double bearing;
};
SlackTrial draw_slack_trial(Draws& draw) {
  const Pose2 pose{draw.between(-20.0, 20.0), draw.between(-20.0, 20.0), draw.angle()};
  const SafetySelf self{pose, draw.between(0.0, 0.2), 0.3, 0.5, 2.5};
  const VelocityCommand nominal{draw.between(-2.0, 2.0), draw.between(-4.0, 4.0)};
  const double t = draw.between(0.0, 10.0);
  return {self, nominal, t, draw.angle()};
}

// Ten random states of the robot within `slack` of (self, nominal) at t, each checked: the filter on `heard`
// extrapolated to a time within the slack's duration returns the state's command unchanged.
void expect_filter_leaves_states_within(Draws& draw, const SafetySelf& self, const VelocityCommand& nominal,
                                        const ControlledPoint& own, const NeighborState& heard, double t,
                                        const SafetyParams& params, const ClearanceSlack& slack, int& checked) {
  const Pose2& pose = self.pose;
  for (int k = 0; k < 10; ++k) {
    const Pose2 moved{pose.x + draw.between(-0.1, 0.1), pose.y + draw.between(-0.1, 0.1),
                      pose.heading + draw.between(-0.3, 0.3)};
    const VelocityCommand command{nominal.v + draw.between(-0.2, 0.2), nominal.omega + draw.between(-1.0, 1.0)};
    const ControlledPoint now = controlled_point(moved, command.v, command.omega, params.lookahead);
    if ((now.position - own.position).norm() > slack.position ||
        (now.velocity - own.velocity).norm() > slack.velocity) {
      continue;
    }
    ++checked;
    const SafetySelf later{moved, self.position_std + draw.between(0.0, slack.position_std), 0.3, 0.5, 2.5};
    const double when = t + draw.between(0.0, slack.duration);
    const std::vector<NeighborState> extrapolated{extrapolate_neighbor(heard, when, kHorizon)};
    const SafetyOutcome out = safety_filter(later, command, extrapolated, params);
    ASSERT_EQ(out.action, SafetyAction::none);
    ASSERT_EQ(out.command.v, command.v);
    ASSERT_EQ(out.command.omega, command.omega);
  }
}

// keeps_clear_of against the filter itself on one neighbour at a time: whenever it holds, the filter on the
// extrapolated neighbour returns the nominal command to the bit. Each random neighbour is also moved along its
// bearing to just where the bound starts to hold (bisection), where the filter's constraint is nearest to
// binding, and to where it just fails, which must still be a distance the filter could need.
TEST(SafetyFilter, KeepsClearOfHoldsOnlyWhereTheFilterLeavesTheCommand) {
  const SafetyParams params;
  int clear = 0;
  int boundary = 0;
  test_support::for_seeded_trials(23, 10000, [&](std::mt19937_64& rng, int /*trial*/) {
    Draws draw{rng};
    const Pose2 pose{draw.between(-50.0, 50.0), draw.between(-50.0, 50.0), draw.angle()};
    const SafetySelf self{pose, draw.between(0.0, 0.2), 0.3, 0.5, 2.5};
    const VelocityCommand nominal =
        limit_wheel_speeds({draw.between(-2.5, 2.5), draw.between(-10.0, 10.0)}, self.wheel_base, self.max_wheel_speed);
    const double t = draw.between(0.0, 10.0);
    const double bearing = draw.angle();
    const auto neighbor = [&](double distance) {
      return NeighborState{t - draw.between(-0.05, 2.0 * kHorizon),
                           {pose.x + distance * std::cos(bearing), pose.y + distance * std::sin(bearing), draw.angle()},
                           draw.between(-2.5, 2.5),
                           draw.between(-10.0, 10.0),
                           draw.between(0.0, 0.2)};
    };
    NeighborState heard = neighbor(draw.between(0.0, 8.0));
    const ControlledPoint own = controlled_point(pose, nominal.v, nominal.omega, params.lookahead);
    const auto holds = [&](const NeighborState& n) {
      return keeps_clear_of(self, own, n, controlled_point(n.pose, n.v, n.omega, params.lookahead), t, kHorizon,
                            params);
    };
    const auto expect_unchanged = [&](const NeighborState& n) {
      const std::vector<NeighborState> now{extrapolate_neighbor(n, t, kHorizon)};
      const SafetyOutcome out = safety_filter(self, nominal, now, params);
      ASSERT_EQ(out.action, SafetyAction::none);
      ASSERT_EQ(out.command.v, nominal.v);
      ASSERT_EQ(out.command.omega, nominal.omega);
    };
    if (holds(heard)) {
      ++clear;
      expect_unchanged(heard);
    }
    // Bisect the distance along the bearing at which the bound starts to hold, this neighbour's state kept.
    const auto at = [&](double distance) {
      NeighborState n = heard;
      n.pose.x = pose.x + distance * std::cos(bearing);
      n.pose.y = pose.y + distance * std::sin(bearing);
      return n;
    };
    double near = 0.0;
    double far = 100.0;
    if (holds(at(near)) || !holds(at(far))) return;
    for (int k = 0; k < 60; ++k) (holds(at(0.5 * (near + far))) ? far : near) = 0.5 * (near + far);
    ++boundary;
    expect_unchanged(at(far));
    // Where it fails, the axles are within D + 2·lookahead + how far the neighbour's point may move + twice
    // what the two points can close in 1/gain: the bound costs no more than that.
    const double reach = 2.0 * self.radius + params.margin + 2.0 * params.lookahead +
                         params.uncertainty_sigmas * (self.position_std + heard.position_std);
    const double speed = std::hypot(heard.v, params.lookahead * heard.omega);
    const double closing = own.velocity.norm() + speed * (1.0 + std::abs(heard.omega) * kHorizon);
    EXPECT_LT(near, reach + 2.0 * params.lookahead + speed * kHorizon + 2.0 * closing / params.gain + 1e-6);
  });
  EXPECT_GT(clear, 2500);
  EXPECT_GT(boundary, 7500);
}

// With a slack, the answer holds for every state within it: the robot moved, turned, commanded otherwise and
// less sure, at a later time, the filter on the neighbour extrapolated then still returns its command.
TEST(SafetyFilter, KeepsClearOfWithASlackHoldsWithinIt) {
  const SafetyParams params;
  const ClearanceSlack slack{0.1, 0.2, 0.2, 0.02};
  int checked = 0;
  test_support::for_seeded_trials(31, 4000, [&](std::mt19937_64& rng, int /*trial*/) {
    Draws draw{rng};
    const auto [self, nominal, t, bearing] = draw_slack_trial(draw);
    const Pose2& pose = self.pose;
    const double distance = draw.between(1.0, 5.0);
    const NeighborState heard{
        t - draw.between(-0.05, 2.0 * kHorizon),
        {pose.x + distance * std::cos(bearing), pose.y + distance * std::sin(bearing), draw.angle()},
        draw.between(-2.5, 2.5),
        draw.between(-6.0, 6.0),
        draw.between(0.0, 0.2)};
    const ControlledPoint theirs = controlled_point(heard.pose, heard.v, heard.omega, params.lookahead);
    const ControlledPoint own = controlled_point(pose, nominal.v, nominal.omega, params.lookahead);
    if (!keeps_clear_of(self, own, heard, theirs, t, kHorizon, params, slack)) return;
    expect_filter_leaves_states_within(draw, self, nominal, own, heard, t, params, slack, checked);
  });
  EXPECT_GT(checked, 3000);
}

// The same at the edge of the bound: each random neighbour bisected along its bearing to where the bound with a
// slack starts to hold, where the filter's constraint is nearest to binding for some state the slack allows; there
// the filter still returns every such state's command.
TEST(SafetyFilter, KeepsClearOfWithASlackHoldsWithinItAtItsEdge) {
  const SafetyParams params;
  const ClearanceSlack slack{0.1, 0.2, 0.2, 0.02};
  int checked = 0;
  test_support::for_seeded_trials(37, 2000, [&](std::mt19937_64& rng, int /*trial*/) {
    Draws draw{rng};
    const auto [self, nominal, t, bearing] = draw_slack_trial(draw);
    const Pose2& pose = self.pose;
    NeighborState heard{t - draw.between(-0.05, 2.0 * kHorizon),
                        {0.0, 0.0, draw.angle()},
                        draw.between(-2.5, 2.5),
                        draw.between(-6.0, 6.0),
                        draw.between(0.0, 0.2)};
    const ControlledPoint own = controlled_point(pose, nominal.v, nominal.omega, params.lookahead);
    const auto at = [&](double distance) {
      NeighborState n = heard;
      n.pose.x = pose.x + distance * std::cos(bearing);
      n.pose.y = pose.y + distance * std::sin(bearing);
      return n;
    };
    const auto holds = [&](const NeighborState& n) {
      return keeps_clear_of(self, own, n, controlled_point(n.pose, n.v, n.omega, params.lookahead), t, kHorizon, params,
                            slack);
    };
    double near = 0.0;
    double far = 100.0;
    if (holds(at(near)) || !holds(at(far))) return;
    for (int k = 0; k < 60; ++k) (holds(at(0.5 * (near + far))) ? far : near) = 0.5 * (near + far);
    heard = at(far);
    expect_filter_leaves_states_within(draw, self, nominal, own, heard, t, params, slack, checked);
  });
  EXPECT_GT(checked, 1500);
}

// The bound gives up nothing that it need not: for a broadcast of this very time, without a slack, it is the
// filter's own constraint, so it holds wherever that constraint keeps a room of 1e-6 of its terms (and never
// where the constraint is broken: KeepsClearOfHoldsOnlyWhereTheFilterLeavesTheCommand).
TEST(SafetyFilter, KeepsClearOfIsTheConstraintItselfForABroadcastOfNow) {
  const SafetyParams params;
  int held = 0;
  test_support::for_seeded_trials(41, 10000, [&](std::mt19937_64& rng, int /*trial*/) {
    Draws draw{rng};
    const Pose2 pose{draw.between(-50.0, 50.0), draw.between(-50.0, 50.0), draw.angle()};
    const SafetySelf self{pose, draw.between(0.0, 0.2), 0.3, 0.5, 2.5};
    const VelocityCommand nominal{draw.between(-2.5, 2.5), draw.between(-10.0, 10.0)};
    const double t = draw.between(0.0, 10.0);
    const double distance = draw.between(0.5, 4.0);
    const double bearing = draw.angle();
    const NeighborState heard{
        t,
        {pose.x + distance * std::cos(bearing), pose.y + distance * std::sin(bearing), draw.angle()},
        draw.between(-2.5, 2.5),
        draw.between(-10.0, 10.0),
        draw.between(0.0, 0.2)};
    const ControlledPoint own = controlled_point(pose, nominal.v, nominal.omega, params.lookahead);
    const ControlledPoint theirs = controlled_point(heard.pose, heard.v, heard.omega, params.lookahead);
    const double reach = 2.0 * self.radius + params.margin + 2.0 * params.lookahead +
                         params.uncertainty_sigmas * (self.position_std + heard.position_std);
    const Eigen::Vector2d d = own.position - theirs.position;
    const Eigen::Vector2d w = own.velocity - theirs.velocity;
    const double room = params.gain * (d.squaredNorm() - reach * reach) + 2.0 * d.dot(w);
    const double terms = params.gain * (d.squaredNorm() + reach * reach) +
                         2.0 * d.norm() * (own.velocity.norm() + theirs.velocity.norm());
    if (room < 1e-6 * terms) return;
    ++held;
    EXPECT_TRUE(keeps_clear_of(self, own, heard, theirs, t, kHorizon, params));
  });
  EXPECT_GT(held, 5000);
}

// Robots abreast at the swarm benchmark's 3 m, moving alike, keep clear, and so does one overtaking 2 m abreast;
// one stopped 1.5 m ahead does not.
TEST(SafetyFilter, KeepsClearOfPassesNeighboursMovingAlikeAndNotOneInTheWay) {
  const SafetyParams params;
  const SafetySelf self{{0.0, 0.0, 0.0}, 0.02, 0.3, 0.5, 2.5};
  const VelocityCommand nominal{0.93, 0.05};
  const ControlledPoint own = controlled_point(self.pose, nominal.v, nominal.omega, params.lookahead);
  const auto clear = [&](const NeighborState& n) {
    return keeps_clear_of(self, own, n, controlled_point(n.pose, n.v, n.omega, params.lookahead), 0.1, 0.2, params);
  };
  EXPECT_TRUE(clear({0.0, {0.0, 3.0, 0.0}, 0.93, 0.0, 0.02}));
  EXPECT_TRUE(clear({0.0, {-3.0, 0.0, 0.0}, 0.93, 0.0, 0.02}));
  // Overtaken 2 m abreast at 2.5 m/s: the points' relative velocity, 1.6 m/s, is across the line between them.
  EXPECT_TRUE(clear({0.0, {0.0, 2.0, 0.0}, 2.5, 0.0, 0.02}));
  EXPECT_FALSE(clear({0.0, {1.5, 0.0, 0.0}, 0.0, 0.0, 0.02}));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(clear({0.0, {0.0, 3.0, 0.0}, 0.93, nan, 0.02}));
  EXPECT_FALSE(clear({nan, {0.0, 3.0, 0.0}, 0.93, 0.0, 0.02}));
  const SafetySelf lost{{0.0, 0.0, nan}, 0.02, 0.3, 0.5, 2.5};
  const NeighborState far{0.0, {0.0, 30.0, 0.0}, 0.0, 0.0, 0.02};
  EXPECT_FALSE(keeps_clear_of(lost, controlled_point(lost.pose, 0.93, 0.0, params.lookahead), far,
                              controlled_point(far.pose, 0.0, 0.0, params.lookahead), 0.1, 0.2, params));
}

TEST(SafetyFilter, BoxedInBrakes) {
  SafetyParams params;
  std::vector<NeighborState> ring;
  // Already inside the safety distance of neighbours all around: no command makes every barrier grow.
  for (int k = 0; k < 6; ++k) {
    const double a = k * std::numbers::pi / 3;
    ring.push_back(neighbor_at(0.5 * std::cos(a), 0.5 * std::sin(a), a + std::numbers::pi, 0.5));
  }
  const SafetyOutcome out = safety_filter({{0.0, 0.0, 0.0}, 0.0, 0.3, 0.5, 2.5}, {1.0, 0.0}, ring, params);
  EXPECT_EQ(out.action, SafetyAction::blocked);
  EXPECT_EQ(out.command.v, 0.0);
  EXPECT_EQ(out.command.omega, 0.0);
}

TEST(SafetyFilter, AnObstacleAheadSlowsTheRobotToItsBarrier) {
  SafetyParams params;
  params.gain = 1.0;  // 1.35 m/s at this distance, below the 2 m/s asked for
  const ObstacleField field({Obstacle::circle({3.0, 0.0}, 1.0, "rock")}, std::nullopt);
  const SafetySelf self{{0.0, 0.0, 0.0}, 0.0, 0.3, 0.5, 2.5};
  std::vector<std::size_t> scratch;
  std::vector<LinearConstraint> statics;
  obstacle_constraints(field, self, params, scratch, statics);
  ASSERT_EQ(statics.size(), 1U);
  const SafetyOutcome out = safety_filter(self, {2.0, 0.0}, {}, params, statics);
  ASSERT_EQ(out.action, SafetyAction::adjusted);
  // Head-on: the point ahead is 2 − lookahead from the rock's edge, and ḣ = −v ≥ −γ·h.
  const double h = (2.0 - params.lookahead) - (0.3 + params.margin + params.lookahead);
  EXPECT_NEAR(out.command.v, params.gain * h, 1e-6);
  EXPECT_NEAR(out.command.omega, 0.0, 1e-6);
  // Driving away is left alone.
  const SafetyOutcome away = safety_filter(self, {-1.0, 0.0}, {}, params, statics);
  EXPECT_EQ(away.action, SafetyAction::none);
}

// The deadlock rule alone: yield_right turns the approach to the place 45° to the right, adds the
// reference's own velocity, and caps the approach's speed.
TEST(SafetyFilter, TheDeadlockRuleTurnsTheApproachToTheRight) {
  const double l = 0.15;
  ReferenceState place;
  place.x = -l;
  place.y = -2.0;
  place.heading = 0.0;
  // At rest 2 m left of a stopped place (controlled points at (0, 0) and (0, −2)), facing +x: the approach (0, −1) turned right is (−1, −1)/√2, slow.
  const VelocityCommand c = yield_right({0.0 - l, 0.0, 0.0}, place, 2.0, 0.5, l);
  const Eigen::Vector2d u(c.v, c.omega * l);  // the controlled point's velocity at heading 0
  EXPECT_NEAR(u.norm(), 0.5, 1e-12);
  EXPECT_NEAR(u.x(), -0.5 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(u.y(), -0.5 / std::sqrt(2.0), 1e-12);
  // A moving place adds its velocity; at the place, only that remains.
  place.v = 1.0;
  const VelocityCommand there = yield_right({place.x, place.y, 0.0}, place, 2.0, 0.5, l);
  EXPECT_NEAR(there.v, 1.0, 1e-12);
  EXPECT_NEAR(there.omega, 0.0, 1e-12);
}

// A hold begins only when the filter acts far from the reference, begins afresh on progress, and once a
// deadlock, lasts until the robot is within kFar of its reference.
TEST(SafetyFilter, HoldClockDeclaresAndEndsDeadlocks) {
  HoldClock hold;
  hold.update(0.0, false, 2.0, 3.0);
  EXPECT_FALSE(hold.since) << "far but never filtered: not held";
  hold.update(1.0, true, 0.4, 3.0);
  EXPECT_FALSE(hold.since) << "filtered near its place: not held";
  hold.update(2.0, true, 2.0, 3.0);
  ASSERT_TRUE(hold.since);
  hold.update(3.0, false, 1.9, 3.0);
  EXPECT_EQ(*hold.since, 2.0) << "a little nearer is no progress";
  hold.update(4.0, false, 1.7, 3.0);
  EXPECT_EQ(*hold.since, 4.0) << "progress restarts the hold, filtered or not";
  EXPECT_FALSE(hold.deadlocked(6.9, 3.0));
  hold.update(7.0, false, 1.7, 3.0);
  EXPECT_TRUE(hold.deadlocked(7.0, 3.0));
  hold.update(8.0, false, 1.0, 3.0);
  EXPECT_TRUE(hold.deadlocked(8.0, 3.0)) << "deadlocked until within kFar, progress or not";
  hold.update(9.0, false, 0.49, 3.0);
  EXPECT_FALSE(hold.since);
}

TEST(SafetyFilter, ParametersAreRefusedWithTheKey) {
  SafetyParams params;
  params.gain = 0.0;
  expect_parameter_refusal([&] { params.validate(); }, "safety.gain", "must be greater than 0");
  params = {};
  params.sensing_radius = std::numeric_limits<double>::infinity();
  EXPECT_THROW(params.validate(), ParameterError);
}

}  // namespace
}  // namespace formation
