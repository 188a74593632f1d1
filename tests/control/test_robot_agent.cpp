// The software of one robot (robot_agent.hpp), driven directly: the extrapolation of a leader's
// broadcast, the plausibility check on every message, the leader-lost failsafe and its recovery.

#include "formation/control/robot_agent.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iostream>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/control/frame_broadcast.hpp"
#include "formation/control/reference_source.hpp"
#include "formation/control/tracking.hpp"
#include "formation/core/angles.hpp"
#include "formation/core/kinematics.hpp"
#include "formation/planning/follower.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/plan_reference.hpp"
#include "formation/sim/scenario.hpp"
#include "support/expect_invalid_argument.hpp"

namespace formation {
namespace {

constexpr double kRoundoff = 1e-9;  // [m, rad] closed forms against the code, coordinates ~100 m
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::uint64_t kOpenLoopSeed = 7;

// A short version of the paper's scenario (same headings, a third of the way), so that planning under
// the sanitizers stays cheap.
Scenario short_scenario() {
  Scenario s;
  s.leader.goal = {40.0, 10.0, deg_to_rad(30.0)};
  return s;
}

// Robot `name` of `plan`, whose index must exist.
std::size_t index(const Plan& plan, const std::string& name) {
  const std::optional<std::size_t> i = plan.index_of(name);
  EXPECT_TRUE(i.has_value()) << name;
  return i.value();
}

// The agent of plan.robots[robot] as the simulator builds it: the scenario's agent parameters, its
// reference in the plan (`reference`, which must outlive the agent) and, for a follower, its offset.
RobotAgent make_agent(const Scenario& scenario, const Plan& plan, const ReferenceSource& reference, std::size_t robot,
                      const Pose2& initial_pose) {
  const std::optional<Eigen::Vector2d> offset =
      plan.parent_of(robot) ? std::optional(plan.robots[robot].offset) : std::nullopt;
  return RobotAgent(scenario.agent(), plan.robots[robot].name, reference, initial_pose, offset);
}

// What the leader would broadcast if it were exactly on its plan.
FrameBroadcast planned_leader_state(const Plan& plan, double t) {
  const ReferenceState r = plan.leader.state_at(t);
  return {t, {r.x, r.y, r.heading}, r.v, r.omega, r.accel, plan.leader.motion_at(t).alpha};
}

// The exact arc of a unicycle with constant (v, ω) from `start` after τ: the textbook closed form,
// in long double so that its cancellation at tiny ω stays far below the tolerance.
Eigen::Vector3d exact_arc(const Pose2& start, double v, double omega, double tau) {
  const long double heading = static_cast<long double>(start.heading) + static_cast<long double>(omega) * tau;
  if (omega == 0.0) {
    return {start.x + v * tau * std::cos(start.heading), start.y + v * tau * std::sin(start.heading),
            static_cast<double>(heading)};
  }
  const long double radius = static_cast<long double>(v) / omega;
  return {
      static_cast<double>(start.x + radius * (std::sin(heading) - std::sin(static_cast<long double>(start.heading)))),
      static_cast<double>(start.y - radius * (std::cos(heading) - std::cos(static_cast<long double>(start.heading)))),
      static_cast<double>(heading)};
}

TEST(Extrapolate, MatchesTheExactConstantSpeedAndTurnRateArc) {
  const Pose2 start{12.0, -7.0, deg_to_rad(150.0)};
  for (const double v : {1.0, 0.3, -0.5}) {
    for (const double omega : {0.0, 1e-7, 0.2, -0.7, 2.0}) {
      // From one control step to longer than the leader timeout, and several turns.
      for (const double tau : {0.0, 0.01, 0.1, 0.5, 3.0, 20.0}) {
        const FrameBroadcast state{100.0, start, v, omega, 0.0, 0.0};
        const FrameMotion frame = extrapolate(state, state.t + tau);
        const Eigen::Vector3d expected = exact_arc(start, v, omega, tau);
        const auto where = ::testing::Message() << "v " << v << " ω " << omega << " τ " << tau;
        EXPECT_NEAR(frame.position.x(), expected.x(), kRoundoff) << where;
        EXPECT_NEAR(frame.position.y(), expected.y(), kRoundoff) << where;
        EXPECT_NEAR(wrap_angle(frame.heading - expected.z()), 0.0, kRoundoff) << where;
        EXPECT_GT(frame.heading, -std::numbers::pi);
        EXPECT_LE(frame.heading, std::numbers::pi);
        EXPECT_NEAR(frame.omega, omega, kRoundoff) << where;
        EXPECT_EQ(frame.alpha, 0.0);
        // The frame moves along its heading at v and accelerates toward the centre, v·ω to the left.
        const Eigen::Vector2d tangent(std::cos(expected.z()), std::sin(expected.z()));
        const Eigen::Vector2d left(-tangent.y(), tangent.x());
        EXPECT_NEAR((frame.velocity - v * tangent).norm(), 0.0, kRoundoff) << where;
        EXPECT_NEAR((frame.acceleration - v * omega * left).norm(), 0.0, kRoundoff) << where;
      }
    }
  }
}

TEST(Extrapolate, BeforeTheStateTimeItIsTheStateItself) {
  const FrameBroadcast state{5.0, {1.0, 2.0, 0.5}, 0.8, 0.1, 0.2, 0.01};
  const FrameMotion frame = extrapolate(state, 4.0);
  EXPECT_TRUE(frame.position == Eigen::Vector2d(1.0, 2.0));
  EXPECT_EQ(frame.heading, 0.5);
  EXPECT_EQ(frame.omega, 0.1);
  EXPECT_NEAR((frame.velocity - 0.8 * Eigen::Vector2d(std::cos(0.5), std::sin(0.5))).norm(), 0.0, kRoundoff);
}

TEST(Extrapolate, ConstantAccelerationOnAStraightLineIsExact) {
  const FrameBroadcast state{0.0, {3.0, 4.0, -2.0}, 0.4, 0.0, 0.25, 0.0};
  for (const double tau : {0.1, 1.0, 4.0}) {
    const FrameMotion frame = extrapolate(state, tau);
    const double distance = 0.4 * tau + 0.5 * 0.25 * tau * tau;
    const Eigen::Vector2d direction(std::cos(-2.0), std::sin(-2.0));
    EXPECT_NEAR((frame.position - (Eigen::Vector2d(3.0, 4.0) + distance * direction)).norm(), 0.0, kRoundoff);
    EXPECT_NEAR((frame.velocity - (0.4 + 0.25 * tau) * direction).norm(), 0.0, kRoundoff);
    EXPECT_NEAR((frame.acceleration - 0.25 * direction).norm(), 0.0, kRoundoff);
  }
}

TEST(Extrapolate, OverOneBroadcastPeriodAgreesWithABruteForceIntegrator) {
  // With α ≠ 0 there is no closed form; over the 0.1 s between broadcasts the extrapolation must agree
  // with a fine integration of ẋ = v(t)·cos θ(t), ẏ = v(t)·sin θ(t) to a few micrometres.
  constexpr double kPeriod = 0.1;            // [s] the default UWB rate
  constexpr double kPeriodTolerance = 1e-5;  // [m]
  const FrameBroadcast state{0.0, {10.0, 20.0, 1.0}, 0.9, 0.15, -0.2, 0.05};
  const auto speed = [&](double t) { return state.v + state.accel * t; };
  const auto heading = [&](double t) { return state.pose.heading + state.omega * t + 0.5 * state.alpha * t * t; };
  // Simpson's rule on 1000 intervals.
  constexpr int kIntervals = 1000;
  Eigen::Vector2d displacement = Eigen::Vector2d::Zero();
  for (int i = 0; i <= kIntervals; ++i) {
    const double t = kPeriod * i / kIntervals;
    const double weight = (i == 0 || i == kIntervals) ? 1.0 : (i % 2 ? 4.0 : 2.0);
    displacement += weight * speed(t) * Eigen::Vector2d(std::cos(heading(t)), std::sin(heading(t)));
  }
  displacement *= kPeriod / kIntervals / 3.0;
  const FrameMotion frame = extrapolate(state, kPeriod);
  EXPECT_NEAR((frame.position - (Eigen::Vector2d(10.0, 20.0) + displacement)).norm(), 0.0, kPeriodTolerance);
  EXPECT_NEAR(frame.heading, heading(kPeriod), kRoundoff);
  EXPECT_NEAR(frame.omega, state.omega + state.alpha * kPeriod, kRoundoff);
  EXPECT_NEAR(frame.velocity.norm(), speed(kPeriod), kRoundoff);
}

TEST(ExtrapolateOverGap, OnACircleIsTheClosedFormArcBeforeDuringAndLongAfterTheGap) {
  // Seeded states on circles (accel = α = 0): the state carried over any gap stays on its circle, and
  // the uncertainty is ½·a·(τ − horizon)² beyond the horizon.
  constexpr double kHorizon = 0.15;
  constexpr double kMaxAccel = 0.5;
  std::mt19937_64 random(26);
  std::uniform_real_distribution<double> coordinate(-50.0, 50.0);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
  std::uniform_real_distribution<double> speed(-1.5, 1.5);
  std::uniform_real_distribution<double> turn(-1.0, 1.0);
  std::uniform_real_distribution<double> age(0.0, 2.0);
  for (int i = 0; i < 200; ++i) {
    const Pose2 start{coordinate(random), coordinate(random), angle(random)};
    const FrameBroadcast state{10.0, start, speed(random), turn(random), 0.0, 0.0};
    const double tau = age(random);
    const GapExtrapolation carried = extrapolate_over_gap(state, state.t + tau, kHorizon, kMaxAccel);
    const Eigen::Vector3d expected = exact_arc(start, state.v, state.omega, tau);
    const auto where = ::testing::Message() << "v " << state.v << " ω " << state.omega << " τ " << tau;
    EXPECT_NEAR(carried.frame.position.x(), expected.x(), kRoundoff) << where;
    EXPECT_NEAR(carried.frame.position.y(), expected.y(), kRoundoff) << where;
    EXPECT_NEAR(wrap_angle(carried.frame.heading - expected.z()), 0.0, kRoundoff) << where;
    // On its circle: at the radius |v/ω| from the centre the state's pose and turn define.
    if (std::abs(state.omega) > 1e-3) {
      const double radius = state.v / state.omega;
      const Eigen::Vector2d centre(start.x - radius * std::sin(start.heading), start.y + radius * std::cos(start.heading));
      EXPECT_NEAR((carried.frame.position - centre).norm(), std::abs(radius), 1e-7) << where;
    }
    EXPECT_NEAR(carried.frame.velocity.norm(), std::abs(state.v), kRoundoff) << where;
    const double gap = std::max(0.0, tau - kHorizon);
    EXPECT_NEAR(carried.gap, gap, kRoundoff) << where;
    EXPECT_NEAR(carried.uncertainty, 0.5 * kMaxAccel * gap * gap, kRoundoff) << where;
  }
}

TEST(ExtrapolateOverGap, HoldsTheSpeedAndTurnRateReachedAtTheHorizon) {
  constexpr double kHorizon = 0.15;
  const FrameBroadcast state{3.0, {1.0, -2.0, 0.4}, 0.8, 0.2, 0.3, -0.1};
  // Before the horizon: extrapolate() itself, bit for bit (what a run without gaps computes).
  for (const double tau : {0.0, 0.05, 0.1, kHorizon}) {
    const GapExtrapolation carried = extrapolate_over_gap(state, state.t + tau, kHorizon, 0.5);
    const FrameMotion plain = extrapolate(state, state.t + tau);
    EXPECT_TRUE(carried.frame.position == plain.position) << tau;
    EXPECT_EQ(carried.frame.heading, plain.heading);
    EXPECT_EQ(carried.gap, 0.0);
    EXPECT_EQ(carried.uncertainty, 0.0);
  }
  // Beyond it: the arc of the speed and turn rate at the horizon, from the pose there.
  const FrameMotion edge = extrapolate(state, state.t + kHorizon);
  const double v = state.v + state.accel * kHorizon;
  const double omega = state.omega + state.alpha * kHorizon;
  for (const double tau : {kHorizon + 1e-9, 0.3, 0.5, 2.0}) {
    const GapExtrapolation carried = extrapolate_over_gap(state, state.t + tau, kHorizon, 0.5);
    const Eigen::Vector3d expected =
        exact_arc({edge.position.x(), edge.position.y(), edge.heading}, v, omega, tau - kHorizon);
    EXPECT_NEAR(carried.frame.position.x(), expected.x(), kRoundoff) << tau;
    EXPECT_NEAR(carried.frame.position.y(), expected.y(), kRoundoff) << tau;
    EXPECT_NEAR(wrap_angle(carried.frame.heading - expected.z()), 0.0, kRoundoff) << tau;
    EXPECT_NEAR(carried.frame.velocity.norm(), v, kRoundoff) << tau;
    EXPECT_NEAR(carried.frame.omega, omega, kRoundoff) << tau;
    EXPECT_EQ(carried.frame.alpha, 0.0);
  }
}

TEST(ExtrapolateOverGap, ItsTangentIsTheCosAndSinOfItsHeadingToTheBit) {
  // Seeded states, a third of them straight (ω = α = 0, where the mean heading's (cos, sin) is reused),
  // before and beyond the horizon: the frame is extrapolate()'s or the held arc's, the tangent (cos, sin).
  constexpr double kHorizon = 0.15;
  std::mt19937_64 random(2501);
  std::uniform_real_distribution<double> coordinate(-50.0, 50.0);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
  std::uniform_real_distribution<double> rate(-1.0, 1.0);
  std::uniform_real_distribution<double> age(0.0, 0.5);
  for (int i = 0; i < 300; ++i) {
    const bool straight = i % 3 == 0;
    const FrameBroadcast state{2.0,
                               {coordinate(random), coordinate(random), i == 3 ? 0.0 : angle(random)},
                               rate(random),
                               straight ? 0.0 : rate(random),
                               rate(random),
                               straight ? 0.0 : rate(random)};
    const double t = state.t + age(random);
    const GapExtrapolation carried = extrapolate_over_gap(state, t, kHorizon, 0.5);
    EXPECT_EQ(carried.tangent.x(), std::cos(carried.frame.heading)) << i;
    EXPECT_EQ(carried.tangent.y(), std::sin(carried.frame.heading)) << i;
    if (t - state.t > kHorizon) continue;
    const FrameMotion plain = extrapolate(state, t);
    EXPECT_TRUE(carried.frame.position == plain.position && carried.frame.velocity == plain.velocity &&
                carried.frame.acceleration == plain.acceleration && carried.frame.heading == plain.heading)
        << i;
  }
}

TEST(FollowerReference, WithItsParentsHeadingVectorGivenIsTheSameToTheBit) {
  std::mt19937_64 random(2502);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
  const auto vector = [&] { return Eigen::Vector2d(unit(random), unit(random)); };
  const auto same = [](const ReferenceState& a, const ReferenceState& b) {
    return a.x == b.x && a.y == b.y && a.heading == b.heading && a.v == b.v && a.omega == b.omega &&
           a.curvature == b.curvature && a.accel == b.accel && a.v_left == b.v_left && a.v_right == b.v_right;
  };
  for (int i = 0; i < 300; ++i) {
    FrameMotion parent;
    parent.position = 20.0 * vector();
    parent.heading = angle(random);
    // Every fourth parent at rest, where the reference's heading comes from the acceleration or `forward`.
    parent.velocity = i % 4 == 0 ? Eigen::Vector2d::Zero() : vector();
    parent.acceleration = i % 8 == 0 ? Eigen::Vector2d::Zero() : vector();
    parent.omega = unit(random);
    parent.alpha = unit(random);
    const Eigen::Vector2d heading = heading_vector(parent.heading);
    const Eigen::Vector2d offset = 3.0 * vector();
    EXPECT_TRUE(same(follower_reference(1.0, parent, offset, heading, 0.3), follower_reference(1.0, parent, offset, 0.3)))
        << i;
    const OffsetMotion moving{offset, vector(), vector()};
    EXPECT_TRUE(same(follower_reference(1.0, parent, moving, heading, 0.3), follower_reference(1.0, parent, moving, 0.3)))
        << i;
  }
}

TEST(RobotAgent, FollowersOfOneParentShareItsMotionAndActAsOnTheirOwn) {
  Scenario s = short_scenario();
  s.control.broadcast_rate = 10.0;  // the states below come every 10th step
  const Plan plan = plan_scenario(s);
  const std::size_t left = index(plan, "left");
  const std::size_t right = index(plan, "right");
  const PlanReference left_reference(plan, left);
  const PlanReference right_reference(plan, right);
  RobotAgent alone = make_agent(s, plan, left_reference, left, initial_poses(plan)[left]);
  RobotAgent sharing = make_agent(s, plan, left_reference, left, initial_poses(plan)[left]);
  RobotAgent sibling = make_agent(s, plan, right_reference, right, initial_poses(plan)[right]);
  EXPECT_FALSE(sibling.parent_motion(0.0).has_value());  // no broadcast yet
  const PlanReference leader_reference(plan, 0);
  EXPECT_FALSE(make_agent(s, plan, leader_reference, 0, initial_poses(plan)[0]).parent_motion(0.0).has_value());
  const double dt = s.sim.dt;
  VelocityCommand previous;
  for (int k = 0; k <= 300; ++k) {
    const double t = k * dt;
    if (k > 0) {
      const WheelSpeeds wheels = wheel_speeds(previous.v, previous.omega, s.robot.wheel_base);
      alone.on_odometry(wheels, dt);
      sharing.on_odometry(wheels, dt);
    }
    // The sibling hears every state; the two others miss those of (1 s, 1.4 s): then the sibling's motion
    // is of another broadcast and must be ignored.
    const bool heard = k % 10 == 0 && !(k > 100 && k < 140);
    if (k % 10 == 0) {
      ASSERT_TRUE(sibling.on_parent_state(planned_leader_state(plan, t)));
    }
    if (heard) {
      ASSERT_TRUE(alone.on_parent_state(planned_leader_state(plan, t)));
      ASSERT_TRUE(sharing.on_parent_state(planned_leader_state(plan, t)));
    }
    // Every fifth step the motion is of another time, also to be ignored.
    const std::optional<RobotAgent::ParentMotion> motion = sibling.parent_motion(k % 5 == 4 ? t - dt : t);
    ASSERT_TRUE(motion.has_value());
    const AgentOutput own = alone.act(t);
    const AgentOutput shared = sharing.act(t, &*motion);
    ASSERT_EQ(own.command.v, shared.command.v) << "t = " << t;
    ASSERT_EQ(own.command.omega, shared.command.omega) << "t = " << t;
    ASSERT_EQ(own.reference.x, shared.reference.x) << "t = " << t;
    ASSERT_EQ(own.reference.y, shared.reference.y) << "t = " << t;
    ASSERT_EQ(own.reference.heading, shared.reference.heading) << "t = " << t;
    ASSERT_EQ(own.reference.v, shared.reference.v) << "t = " << t;
    ASSERT_EQ(own.reference.omega, shared.reference.omega) << "t = " << t;
    previous = own.command;
  }
  EXPECT_EQ(alone.gaps().count, 1u);
  EXPECT_EQ(sharing.gaps().count, alone.gaps().count);
  EXPECT_EQ(sharing.gaps().total_s, alone.gaps().total_s);
}

// `count` agents at seeded random places, each made twice: to act alone and in the simulator's arrays; every
// 7th from the 4th updates its filter with the ranges themselves (ranges mode), the others with fixes.
struct TwinAgents {
  std::vector<RobotAgent> alone, together;
  std::vector<Pose2> starts;
};
TwinAgents twin_agents(const Scenario& s, const ReferenceSource& reference, std::size_t count, std::mt19937_64& rng) {
  AgentParams ranges_mode = s.agent();
  ranges_mode.ekf.update = UwbUpdate::ranges;
  std::uniform_real_distribution<double> place(-20.0, 20.0);
  TwinAgents twins;
  for (std::size_t i = 0; i < count; ++i) {
    const Pose2 start{place(rng), place(rng), 0.1 * place(rng)};
    twins.starts.push_back(start);
    for (std::vector<RobotAgent>* agents : {&twins.alone, &twins.together}) {
      agents->emplace_back(i % 7 == 3 ? ranges_mode : s.agent(), "r" + std::to_string(i), reference, start);
    }
  }
  return twins;
}

// The two agents' pose estimates and covariances are the same to the bit.
void expect_same_estimate(const RobotAgent& a, const RobotAgent& b, const std::string& label) {
  const auto bits = [](double value) { return std::bit_cast<std::uint64_t>(value); };
  ASSERT_EQ(bits(a.estimate().x), bits(b.estimate().x)) << label;
  ASSERT_EQ(bits(a.estimate().y), bits(b.estimate().y)) << label;
  ASSERT_EQ(bits(a.estimate().heading), bits(b.estimate().heading)) << label;
  ASSERT_TRUE(a.estimate_covariance() == b.estimate_covariance()) << label;
}

// The simulator's way, act in two halves with the Kanayama law over several robots at once between them,
// gives act's output to the bit: a leader and a follower, with a gap in the broadcasts that brakes the
// follower (begin_act finishes the step) and a stretch before its first broadcast (no command to make).
// The simulator's odometry over a chunk of agents (one EKF kernel for the fix-mode filters, a ranges-mode
// filter on its own) leaves each agent as its own on_odometry does, to the bit, over more than one block.
TEST(RobotAgent, OdometryOverManyAgentsIsEachAgentsOwnToTheBit) {
  const Scenario s = short_scenario();
  const Plan plan = plan_scenario(s);
  const PlanReference reference(plan, 0);
  constexpr std::size_t kAgents = 70;
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> wheel(-1.2, 1.2);
  auto [alone, together, starts] = twin_agents(s, reference, kAgents, rng);
  const auto bits = [](double value) { return std::bit_cast<std::uint64_t>(value); };
  for (int k = 0; k < 30; ++k) {
    std::vector<WheelSpeeds> measured;
    for (std::size_t i = 0; i < kAgents; ++i) measured.push_back({wheel(rng), wheel(rng)});
    for (std::size_t i = 0; i < kAgents; ++i) alone[i].on_odometry(measured[i], s.sim.dt);
    RobotAgent::on_odometry(together, measured, s.sim.dt);
    for (std::size_t i = 0; i < kAgents; ++i) {
      expect_same_estimate(alone[i], together[i], "agent " + std::to_string(i) + ", step " + std::to_string(k));
      const NeighborState na = alone[i].neighbor_state(0.0), nb = together[i].neighbor_state(0.0);
      ASSERT_EQ(bits(na.v), bits(nb.v)) << "agent " << i;
      ASSERT_EQ(bits(na.omega), bits(nb.omega)) << "agent " << i;
    }
  }
  test_support::expect_invalid_argument(
      [&] { RobotAgent::on_odometry(together, std::vector<WheelSpeeds>(3), s.sim.dt); },
      "RobotAgent::on_odometry: arrays of one size (70 agents, 3 encoder readings)");
}

// The simulator's ranging over a chunk of agents (one batch of fixes for the fix-mode ones, a ranges-mode agent
// on its own) leaves each agent as its own on_ranges does, to the bit, with the same statuses.
TEST(RobotAgent, RangesOverManyAgentsAreEachAgentsOwnToTheBit) {
  const Scenario s = short_scenario();
  const Plan plan = plan_scenario(s);
  const PlanReference reference(plan, 0);
  constexpr std::size_t kAgents = 70;
  std::mt19937_64 rng(43);
  std::uniform_real_distribution<double> place(-6.0, 6.0);
  std::normal_distribution<double> noise(0.0, s.uwb.range_noise_std);
  auto [alone, together, starts] = twin_agents(s, reference, kAgents, rng);
  std::vector<Eigen::Vector3d> tags;
  for (const Pose2& start : starts) tags.emplace_back(start.x + place(rng), start.y, s.uwb.tag_height);
  const auto bits = [](double value) { return std::bit_cast<std::uint64_t>(value); };
  for (int k = 0; k < 5; ++k) {
    std::vector<std::vector<RangeMeasurement>> ranges(kAgents);
    for (std::size_t i = 0; i < kAgents; ++i) {
      for (std::size_t a = 0; a < s.uwb.anchors.size(); ++a) {
        // Now and then a gross outlier, so that some fixes search for it.
        const double outlier = (i + a + static_cast<std::size_t>(k)) % 11 == 0 ? 4.0 : 0.0;
        ranges[i].push_back({a, (tags[i] - s.uwb.anchors[a]).norm() + noise(rng) + outlier, 0});
      }
    }
    std::vector<UwbStatus> statuses(kAgents);
    RobotAgent::on_ranges(together, ranges, statuses);
    for (std::size_t i = 0; i < kAgents; ++i) {
      ASSERT_EQ(statuses[i], alone[i].on_ranges(ranges[i])) << "agent " << i << ", round " << k;
      expect_same_estimate(alone[i], together[i], "agent " + std::to_string(i) + ", round " + std::to_string(k));
      ASSERT_EQ(bits(alone[i].last_fix().position.x()), bits(together[i].last_fix().position.x())) << "agent " << i;
      ASSERT_EQ(bits(alone[i].last_fix().position.y()), bits(together[i].last_fix().position.y())) << "agent " << i;
      ASSERT_TRUE(alone[i].last_fix().covariance == together[i].last_fix().covariance) << "agent " << i;
    }
  }
  std::vector<UwbStatus> statuses(kAgents);
  test_support::expect_invalid_argument(
      [&] { RobotAgent::on_ranges(together, std::vector<std::vector<RangeMeasurement>>(3), statuses); },
      "RobotAgent::on_ranges: arrays of one size (70 agents, 3 range sets, 70 statuses)");
}

TEST(RobotAgent, ActInTwoHalvesWithTheLawOverManyRobotsIsActToTheBit) {
  const Scenario s = short_scenario();
  const Plan plan = plan_scenario(s);
  const std::size_t left = index(plan, "left");
  const PlanReference leader_reference(plan, 0);
  const PlanReference left_reference(plan, left);
  std::vector<RobotAgent> whole, halves;
  for (std::vector<RobotAgent>* agents : {&whole, &halves}) {
    agents->push_back(make_agent(s, plan, leader_reference, 0, initial_poses(plan)[0]));
    agents->push_back(make_agent(s, plan, left_reference, left, initial_poses(plan)[left]));
  }
  const double dt = s.sim.dt;
  std::vector<VelocityCommand> previous(2);
  std::size_t braked = 0;
  for (int k = 0; k <= 400; ++k) {
    const double t = k * dt;
    for (std::size_t r = 0; r < 2; ++r) {
      if (k == 0) continue;
      const WheelSpeeds wheels = wheel_speeds(previous[r].v, previous[r].omega, s.robot.wheel_base);
      whole[r].on_odometry(wheels, dt);
      halves[r].on_odometry(wheels, dt);
    }
    if (k % 10 == 0 && k >= 50 && !(k > 150 && k < 300)) {
      ASSERT_TRUE(whole[1].on_parent_state(planned_leader_state(plan, t)));
      ASSERT_TRUE(halves[1].on_parent_state(planned_leader_state(plan, t)));
    }
    std::vector<RobotAgent::Step> steps;
    std::vector<ReferenceState> references;
    std::vector<Pose2> estimates;
    for (RobotAgent& agent : halves) {
      steps.push_back(agent.begin_act(t));
      if (!steps.back().tracking) continue;
      references.push_back(steps.back().tracking->reference);
      estimates.push_back(steps.back().tracking->estimate);
    }
    std::vector<VelocityCommand> commands(references.size());
    kanayama_controls(references, estimates, s.agent().control.gains, commands);
    std::size_t next = 0;
    for (RobotAgent::Step& step : steps) {
      if (step.tracking) step.output.command = commands[next++];
    }
    for (std::size_t r = 0; r < 2; ++r) {
      const AgentOutput expected = whole[r].act(t);
      const AgentOutput actual = halves[r].finish_act(t, steps[r]);
      ASSERT_EQ(actual.status, expected.status) << "t = " << t << ", robot " << r;
      ASSERT_EQ(std::bit_cast<std::uint64_t>(actual.command.v), std::bit_cast<std::uint64_t>(expected.command.v))
          << "t = " << t << ", robot " << r;
      ASSERT_EQ(std::bit_cast<std::uint64_t>(actual.command.omega),
                std::bit_cast<std::uint64_t>(expected.command.omega))
          << "t = " << t << ", robot " << r;
      ASSERT_EQ(actual.reference.x, expected.reference.x) << "t = " << t << ", robot " << r;
      braked += actual.status == AgentStatus::parent_lost;
      previous[r] = expected.command;
    }
  }
  EXPECT_GT(braked, 0U);  // the failsafe's steps were among those compared
}

TEST(RobotAgent, FollowerRidesOutAGapInItsLeadersStatesAndCountsIt) {
  Scenario s = short_scenario();
  s.control.broadcast_rate = 10.0;  // the states below come every 10th step
  const Plan plan = plan_scenario(s);
  const std::size_t left = index(plan, "left");
  const PlanReference reference(plan, left);
  RobotAgent agent = make_agent(s, plan, reference, left, initial_poses(plan)[left]);
  const double dt = s.sim.dt;
  // States every 0.1 s, but none in (5 s, 5.4 s) and (8 s, 8.3 s): two gaps, shorter than the timeout.
  const auto heard = [](int k) { return k % 10 == 0 && !(k > 500 && k < 540) && !(k > 800 && k < 830); };
  const double horizon = 1.5 / *s.control.broadcast_rate;
  // The tally the agent must keep, counted here step by step from the ages of the states.
  GapReport expected;
  bool in_gap = false;
  double last_heard = 0.0;
  VelocityCommand previous;
  for (int k = 0; k <= 1000; ++k) {
    const double t = k * dt;
    if (k > 0) agent.on_odometry(wheel_speeds(previous.v, previous.omega, s.robot.wheel_base), dt);
    if (heard(k)) {
      ASSERT_TRUE(agent.on_parent_state(planned_leader_state(plan, t)));
      last_heard = t;
    }
    const AgentOutput out = agent.act(t);
    previous = out.command;
    EXPECT_EQ(out.status, AgentStatus::tracking) << "t = " << t;
    const double beyond = t - last_heard - horizon;
    if (t - last_heard > horizon) {
      expected.count += in_gap ? 0 : 1;
      expected.total_s += dt;
      expected.longest_s = std::max(expected.longest_s, beyond);
    }
    in_gap = t - last_heard > horizon;
  }
  const GapReport& gaps = agent.gaps();
  EXPECT_EQ(gaps.count, 2u);
  EXPECT_EQ(gaps.count, expected.count);
  EXPECT_NEAR(gaps.total_s, expected.total_s, 1e-9);
  // The longest: the state of 5 s carried to 5.39 s, 0.24 s beyond the 0.15 s horizon.
  EXPECT_NEAR(gaps.longest_s, 0.24, 1e-9);
  EXPECT_NEAR(gaps.longest_s, expected.longest_s, 1e-12);
  EXPECT_NEAR(gaps.max_uncertainty_m, 0.5 * s.control.max_decel * 0.24 * 0.24, 1e-9);
}

TEST(Plausible, RejectsNonFiniteStaleAndImpossibleStates) {
  const FrameBroadcast good{2.0, {1.0, 2.0, 0.3}, 1.0, 0.2, 0.1, 0.0};
  EXPECT_TRUE(plausible(good, 1.0, 5.0, 20.0));
  EXPECT_TRUE(plausible(good, 2.0, 5.0, 20.0));   // a repeat of the latest time is not in the past
  EXPECT_FALSE(plausible(good, 2.5, 5.0, 20.0));  // older than the latest
  EXPECT_FALSE(plausible(good, 1.0, 0.5, 20.0));  // faster than max_speed
  EXPECT_FALSE(plausible(good, 1.0, 5.0, 0.1));   // turning faster than max_omega
  FrameBroadcast reverse = good;
  reverse.v = -6.0;
  EXPECT_FALSE(plausible(reverse, 1.0, 5.0, 20.0));
  for (int field = 0; field < 8; ++field) {
    for (const double bad : {kNaN, std::numeric_limits<double>::infinity()}) {
      FrameBroadcast s = good;
      double* targets[] = {&s.t, &s.pose.x, &s.pose.y, &s.pose.heading, &s.v, &s.omega, &s.accel, &s.alpha};
      *targets[field] = bad;
      EXPECT_FALSE(plausible(s, 1.0, 5.0, 20.0)) << "field " << field << " = " << bad;
    }
  }
}

TEST(RobotAgent, DropsAndCountsImplausibleFrameBroadcastsAndIgnoresThem) {
  const Scenario s = short_scenario();
  const Plan plan = plan_scenario(s);
  const std::size_t left = index(plan, "left");
  const std::vector<Pose2> starts = initial_poses(plan);
  const PlanReference reference(plan, left);
  RobotAgent clean = make_agent(s, plan, reference, left, starts[left]);
  RobotAgent noisy = make_agent(s, plan, reference, left, starts[left]);
  const double max_speed = 2.0 * plan.params.robot.max_wheel_speed;  // the receiver's documented allowance

  std::size_t expected_drops = 0;
  for (int k = 0; k <= 50; ++k) {
    const double t = 0.1 * k;
    const FrameBroadcast state = planned_leader_state(plan, t);
    ASSERT_TRUE(clean.on_parent_state(state));
    ASSERT_TRUE(noisy.on_parent_state(state));
    // Between the good messages, garbage: each must be refused and counted.
    FrameBroadcast nan_pose = state;
    nan_pose.pose.x = kNaN;
    FrameBroadcast stale = state;
    stale.t = t - 0.05;
    FrameBroadcast too_fast = state;
    too_fast.v = 1.01 * max_speed;
    FrameBroadcast spinning = state;
    spinning.omega = 1e3;
    FrameBroadcast nan_time = state;
    nan_time.t = kNaN;
    for (const FrameBroadcast& bad : {nan_pose, stale, too_fast, spinning, nan_time}) {
      EXPECT_FALSE(noisy.on_parent_state(bad)) << "t = " << t;
      ++expected_drops;
    }
    EXPECT_EQ(noisy.dropped_messages(), expected_drops);
    // The refused messages changed nothing: both agents command the same.
    for (int j = 0; j < 10; ++j) {
      const double now = t + 0.01 * j;
      const AgentOutput a = clean.act(now);
      const AgentOutput b = noisy.act(now);
      ASSERT_EQ(a.command.v, b.command.v) << "t = " << now;
      ASSERT_EQ(a.command.omega, b.command.omega) << "t = " << now;
      ASSERT_EQ(a.reference.x, b.reference.x);
      ASSERT_EQ(a.status, AgentStatus::tracking);
    }
  }
  EXPECT_EQ(clean.dropped_messages(), 0u);
  EXPECT_EQ(noisy.dropped_messages(), 51u * 5u);
}

TEST(RobotAgent, FollowerWaitsForItsLeaderWithoutMoving) {
  const Scenario s = short_scenario();
  const Plan plan = plan_scenario(s);
  const std::size_t right = index(plan, "right");
  const PlanReference reference(plan, right);
  RobotAgent agent = make_agent(s, plan, reference, right, initial_poses(plan)[right]);
  for (int k = 0; k < 20; ++k) {
    const AgentOutput out = agent.act(0.01 * k);
    EXPECT_EQ(out.status, AgentStatus::waiting_for_parent);
    EXPECT_EQ(out.command.v, 0.0);
    EXPECT_EQ(out.command.omega, 0.0);
  }
}

// Agents on one shared copy of the parameters act as agents on copies of their own; none is refused.
TEST(RobotAgent, OnSharedParametersActsAsOnItsOwnCopyAndRefusesNone) {
  const Scenario s = short_scenario();
  const Plan plan = plan_scenario(s);
  const PlanReference reference(plan, 0);
  const auto shared = std::make_shared<const AgentParams>(s.agent());
  RobotAgent own(s.agent(), "leader", reference, initial_poses(plan)[0]);
  RobotAgent on_shared(shared, "leader", reference, initial_poses(plan)[0]);
  for (int k = 0; k < 50; ++k) {
    const double t = 0.01 * k;
    own.on_odometry({0.4, 0.5}, 0.01);
    on_shared.on_odometry({0.4, 0.5}, 0.01);
    const AgentOutput a = own.act(t);
    const AgentOutput b = on_shared.act(t);
    EXPECT_EQ(a.command.v, b.command.v) << t;
    EXPECT_EQ(a.command.omega, b.command.omega) << t;
  }
  test_support::expect_invalid_argument(
      [&] { RobotAgent none(std::shared_ptr<const AgentParams>(), "leader", reference, initial_poses(plan)[0]); },
      "RobotAgent: no parameters (a null std::shared_ptr<const AgentParams>)");
}

// Drives an open-loop follower with leader broadcasts at the UWB rate whose poses carry Gaussian jitter
// (position σ_p, heading σ_θ), stepping it at sim.dt in between; returns every command.
std::vector<VelocityCommand> open_loop_commands(const Scenario& s, const Plan& plan, std::size_t robot, double duration,
                                                double sigma_position, double sigma_heading,
                                                const std::function<Pose2(double)>& leader_pose) {
  const PlanReference reference(plan, robot);
  RobotAgent agent = make_agent(s, plan, reference, robot, initial_poses(plan)[robot]);
  std::mt19937_64 rng(kOpenLoopSeed);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<VelocityCommand> commands;
  const double period = 1.0 / s.uwb.rate;
  const int steps_per_broadcast = static_cast<int>(std::lround(period / s.sim.dt));
  for (int k = 0; k * s.sim.dt <= duration; ++k) {
    const double t = k * s.sim.dt;
    if (k % steps_per_broadcast == 0) {
      Pose2 pose = leader_pose(t);
      pose.x += sigma_position * unit(rng);
      pose.y += sigma_position * unit(rng);
      pose.heading += sigma_heading * unit(rng);
      EXPECT_TRUE(agent.on_parent_state({t, pose, 0.0, 0.0, 0.0, 0.0}));
    }
    commands.push_back(agent.act(t).command);
  }
  return commands;
}

Scenario open_loop_scenario() {
  Scenario s = short_scenario();
  s.control.mode = ControlMode::open_loop;
  return s;
}

TEST(RobotAgent, OpenLoopFollowerDoesNotActOnJitterShorterThanItsChord) {
  // A leader at rest whose estimate jitters by 2 cm and 0.2°: 10 m behind it the desired point jitters by
  // ~4 cm, below the 0.5 m chord, so the follower stays still. Differentiating every broadcast (chord 0)
  // turns the same jitter into turn-rate commands of several rad/s: the paper's eq 22 at low speed.
  Scenario s = open_loop_scenario();
  const Plan plan = plan_scenario(s);
  const std::size_t left = index(plan, "left");
  const Pose2 start = initial_poses(plan)[0];
  const auto at_rest = [&](double) { return start; };
  for (const VelocityCommand& command : open_loop_commands(s, plan, left, 5.0, 0.02, deg_to_rad(0.2), at_rest)) {
    EXPECT_EQ(command.v, 0.0);
    EXPECT_EQ(command.omega, 0.0);
  }
  s.control.open_loop_min_chord = 0.0;  // the agent's parameter, not the plan's
  double worst_omega = 0.0;
  for (const VelocityCommand& command : open_loop_commands(s, plan, left, 5.0, 0.02, deg_to_rad(0.2), at_rest)) {
    worst_omega = std::max(worst_omega, std::abs(command.omega));
  }
  EXPECT_GT(worst_omega, 1.0);
}

TEST(RobotAgent, OpenLoopFollowerFollowsEachChordsHeadingAndDrivesAtItsSpeed) {
  // A leader driving a circle of radius 20 m at 1 m/s, broadcast without noise: the follower's commands
  // turn it with the chords' headings, and its speed is the chord's length over its time.
  const Scenario s = open_loop_scenario();
  const Plan plan = plan_scenario(s);
  const std::size_t left = index(plan, "left");
  const Pose2 start = initial_poses(plan)[0];
  constexpr double kRadius = 20.0;
  constexpr double kSpeed = 1.0;
  const auto circling = [&](double t) {
    const double angle = kSpeed * t / kRadius;
    return Pose2{start.x + kRadius * std::sin(angle), start.y + kRadius * (1.0 - std::cos(angle)), angle};
  };
  const std::vector<VelocityCommand> commands = open_loop_commands(s, plan, left, 30.0, 0.0, 0.0, circling);
  // The follower's desired point, carried by the leader's frame, moves on a concentric circle of radius
  // |C − o| (C the centre in the leader's frame) at the leader's turn rate. Integrated, the commanded turn
  // follows the direction of that point's motion: a chord's heading is the motion's at its middle, the next
  // chord is complete one chord later, at the next broadcast, and is turned to over one more broadcast,
  // so the lag is within the turn of two chords and two broadcasts.
  const Eigen::Vector2d offset = plan.robots[left].offset;
  const double follower_speed = kSpeed / kRadius * (Eigen::Vector2d(0.0, kRadius) - offset).norm();
  const double chord_time = s.control.open_loop_min_chord / follower_speed;
  const auto desired = [&](double t) {
    const Pose2 leader = circling(t);
    return follower_position({leader.x, leader.y}, leader.heading, offset);
  };
  double heading = initial_poses(plan)[left].heading;
  for (std::size_t k = 0; k < commands.size(); ++k) {
    const double t = static_cast<double>(k) * s.sim.dt;
    heading += commands[k].omega * s.sim.dt;
    ASSERT_TRUE(std::isfinite(commands[k].omega));
    if (t > 5.0) {
      const Eigen::Vector2d motion = desired(t + 1e-4) - desired(t - 1e-4);
      const double expected = std::atan2(motion.y(), motion.x());
      EXPECT_LT(std::abs(wrap_angle(heading - expected)), kSpeed / kRadius * (2.0 * chord_time + 2.0 / s.uwb.rate))
          << "t = " << t;
      EXPECT_NEAR(commands[k].v, follower_speed, 1e-3 * follower_speed) << "t = " << t;
    }
  }
}

TEST(RobotAgent, OpenLoopFollowerStopsWhereItsDesiredPointStops) {
  // A leader drives 5 m straight ahead at 1 m/s and stops; its last metre completes no chord of 0.5 m
  // after the last one. The follower's commands take it at most as far as its desired point went, and it
  // comes to rest: no command moves it after the leader's stop plus one chord's time.
  const Scenario s = open_loop_scenario();
  const Plan plan = plan_scenario(s);
  const std::size_t left = index(plan, "left");
  const Pose2 start = initial_poses(plan)[0];
  constexpr double kDistance = 5.0;
  const auto drive_and_stop = [&](double t) {
    const double travelled = std::min(t, kDistance);
    return Pose2{start.x + travelled * std::cos(start.heading), start.y + travelled * std::sin(start.heading),
                 start.heading};
  };
  const std::vector<VelocityCommand> commands = open_loop_commands(s, plan, left, 12.0, 0.0, 0.0, drive_and_stop);
  double driven = 0.0;
  for (std::size_t k = 0; k < commands.size(); ++k) {
    const double t = static_cast<double>(k) * s.sim.dt;
    EXPECT_GE(commands[k].v, 0.0);
    driven += commands[k].v * s.sim.dt;
    if (t > kDistance + s.control.open_loop_min_chord + 2.0 / s.uwb.rate) {
      EXPECT_EQ(commands[k].v, 0.0) << "t = " << t;
    }
  }
  EXPECT_LE(driven, kDistance + 1e-9);
  EXPECT_GT(driven, kDistance - s.control.open_loop_min_chord);
}

TEST(RobotAgent, LeaderTracksThePlanThenHoldsAndBroadcastsItsEstimate) {
  const Scenario s = short_scenario();
  const Plan plan = plan_scenario(s);
  const Pose2 start = initial_poses(plan)[0];
  const PlanReference reference(plan, 0);
  RobotAgent leader = make_agent(s, plan, reference, 0, start);
  const AgentOutput first = leader.act(0.0);
  EXPECT_EQ(first.status, AgentStatus::tracking);
  EXPECT_EQ(first.reference.x, reference_at(plan, 0, 0.0).x);
  // Its broadcast after acting carries its estimate, not its plan nor its reference.
  leader.on_odometry({0.5, 0.5}, 1.0);  // 0.5 m straight ahead, as far as the robot can tell
  const AgentOutput acted = leader.act(1.0);
  EXPECT_GT(std::hypot(acted.reference.x - leader.estimate().x, acted.reference.y - leader.estimate().y), 0.1);
  const FrameBroadcast said = leader.broadcast(1.0);
  EXPECT_EQ(said.t, 1.0);
  EXPECT_EQ(said.pose.x, leader.estimate().x);
  EXPECT_EQ(said.pose.y, leader.estimate().y);
  EXPECT_EQ(said.pose.heading, leader.estimate().heading);
  EXPECT_NEAR(said.pose.x, start.x + 0.5 * std::cos(start.heading), kRoundoff);
  EXPECT_EQ(said.v, acted.reference.v);
  const double end = plan.leader.duration();
  const AgentOutput after = leader.act(end + 1.0);
  EXPECT_EQ(after.status, AgentStatus::holding);
  EXPECT_NEAR(after.reference.v, 0.0, 1e-12);
}

// Whether a robot's safety filter could be handed a state of this type as a neighbour's.
template <typename State>
constexpr bool heard_as_neighbor = requires(RobotAgent& agent, const State& state) {
  agent.on_neighbor_state(std::size_t{0}, state);
};
// The safety filter keeps clear of where neighbours are (their estimates, NeighborState), never of the frames
// followers hand their children (FrameBroadcast).
static_assert(heard_as_neighbor<NeighborState> && !heard_as_neighbor<FrameBroadcast>);

TEST(RobotAgent, FollowerBroadcastsTheFrameItSteersToWhileTrackingAndItsEstimateWithoutAReference) {
  const Scenario s = short_scenario();
  const Plan plan = plan_scenario(s);
  const std::size_t left = index(plan, "left");
  const PlanReference reference(plan, left);
  // Placed off its plan, so that its estimate and its reference differ.
  const Pose2 start = initial_poses(plan)[left];
  RobotAgent agent = make_agent(s, plan, reference, left, {start.x + 0.3, start.y - 0.2, start.heading + 0.05});
  // Its own follower, 2 m behind it, hears every broadcast.
  const PlanReference child_reference(plan, left);
  RobotAgent child(s.agent(), "child", child_reference, {start.x - 2.0, start.y, start.heading},
                   Eigen::Vector2d(-2.0, 0.0));
  const double dt = s.sim.dt;
  constexpr int kBroadcastEvery = 10;                 // 10 Hz
  constexpr int kFirstState = 50;                     // waiting for its parent until 0.5 s
  constexpr int kSilentFrom = 800, kBackFrom = 1000;  // its parent silent from 8 s to 10 s: braking from 8.5 s
  VelocityCommand previous;
  std::optional<FrameBroadcast> last_said;
  std::vector<AgentStatus> statuses;
  int apart_while_tracking = 0;  // broadcasts of a reference more than 5 cm from the estimate
  for (int k = 0; k <= 1300; ++k) {
    const double t = k * dt;
    if (k > 0) agent.on_odometry(wheel_speeds(previous.v, previous.omega, s.robot.wheel_base), dt);
    const bool parent_speaks = k >= kFirstState && (k <= kSilentFrom || k >= kBackFrom);
    if (k % kBroadcastEvery == 0 && parent_speaks) {
      ASSERT_TRUE(agent.on_parent_state(planned_leader_state(plan, t)));
    }
    // Not acted at t yet: no reference of its own at t, its estimate.
    const FrameBroadcast early = agent.broadcast(t);
    EXPECT_EQ(early.pose.x, agent.estimate().x) << "t = " << t;
    EXPECT_EQ(early.pose.y, agent.estimate().y) << "t = " << t;
    const AgentOutput out = agent.act(t);
    previous = out.command;
    if (statuses.empty() || statuses.back() != out.status) statuses.push_back(out.status);
    if (k % kBroadcastEvery != 0) continue;
    const FrameBroadcast said = agent.broadcast(t);
    const Pose2 own = agent.estimate();
    if (out.status == AgentStatus::tracking) {
      if (std::hypot(out.reference.x - own.x, out.reference.y - own.y) > 0.05) ++apart_while_tracking;
      EXPECT_EQ(said.pose.x, out.reference.x) << "t = " << t;
      EXPECT_EQ(said.pose.y, out.reference.y) << "t = " << t;
      EXPECT_EQ(said.pose.heading, out.reference.heading) << "t = " << t;  // moving all along
    } else {
      EXPECT_EQ(said.pose.x, own.x) << "t = " << t;
      EXPECT_EQ(said.pose.y, own.y) << "t = " << t;
      EXPECT_EQ(said.pose.heading, own.heading) << "t = " << t;
    }
    // The speeds are its reference's whatever the pose: a switch moves the pose by the robot's distance from its
    // reference, and the child accepts every state.
    EXPECT_EQ(said.v, out.reference.v) << "t = " << t;
    EXPECT_EQ(said.omega, out.reference.omega) << "t = " << t;
    EXPECT_EQ(said.accel, out.reference.accel) << "t = " << t;
    EXPECT_TRUE(child.on_parent_state(said)) << "t = " << t;
    if (last_said) {
      const FrameMotion carried = extrapolate(*last_said, t);
      const double jump = std::hypot(said.pose.x - carried.position.x(), said.pose.y - carried.position.y());
      const double apart = std::hypot(out.reference.x - own.x, out.reference.y - own.y);
      const double carried_error = std::hypot(carried.position.x() - own.x, carried.position.y() - own.y);
      EXPECT_LE(jump, apart + carried_error + kRoundoff) << "t = " << t;
    }
    last_said = said;
    // What its neighbours' safety filters hear is where it is, never the frame it hands its child.
    const NeighborState heard = agent.neighbor_state(t);
    EXPECT_EQ(heard.pose.x, own.x);
    EXPECT_EQ(heard.pose.y, own.y);
    static_cast<void>(child.act(t));
  }
  EXPECT_EQ(child.dropped_messages(), 0u);
  EXPECT_GT(apart_while_tracking, 0);
  EXPECT_EQ(statuses, (std::vector<AgentStatus>{AgentStatus::waiting_for_parent, AgentStatus::tracking,
                                                AgentStatus::parent_lost, AgentStatus::tracking}));
}

// The rule of control.broadcast_rate: a broadcast every broadcast_period steps from the first, a whole
// number of steps apart, against the rate itself; none given is every control step (open_loop: the UWB rate's).
TEST(BroadcastRate, ABroadcastEveryWholeNumberOfControlStepsFromTheFirst) {
  std::mt19937_64 random(26);
  const double steps_of[] = {0.001, 0.002, 0.005, 0.01, 0.02, 0.05};
  for (int trial = 0; trial < 200; ++trial) {
    const double dt = steps_of[std::uniform_int_distribution<std::size_t>(0, std::size(steps_of) - 1)(random)];
    const std::size_t every = std::uniform_int_distribution<std::size_t>(1, 60)(random);
    const double rate = 1.0 / (static_cast<double>(every) * dt);
    ASSERT_EQ(broadcast_period(rate, ControlMode::closed_loop, 10.0, dt), every) << rate << " Hz at dt = " << dt;
    Scenario s;
    s.sim.dt = dt;
    s.control.broadcast_rate = rate;
    ASSERT_NO_THROW(s.validate()) << rate << " Hz at dt = " << dt;
    EXPECT_EQ(broadcast_period(s), every);
    EXPECT_NEAR(s.agent().broadcast_interval(), 1.0 / rate, 1e-12);
    // Brute force: the steps whose time is a whole number of broadcast intervals.
    const std::size_t steps = std::uniform_int_distribution<std::size_t>(1, 500)(random);
    std::size_t count = 0;
    for (std::size_t k = 0; k < steps; ++k) {
      const double periods = static_cast<double>(k) * dt * rate;
      const bool whole = std::abs(periods - std::round(periods)) < 1e-6;
      ASSERT_EQ(broadcasts_at(k, every), whole) << "step " << k << " of " << every;
      count += whole ? 1 : 0;
    }
    EXPECT_EQ(count, (steps + every - 1) / every);
  }
  EXPECT_EQ(broadcast_period(100.0, ControlMode::open_loop, 10.0, 0.01), 1u) << "a rate given holds in open_loop too";
  EXPECT_EQ(broadcast_period(std::nullopt, ControlMode::closed_loop, 10.0, 0.01), 1u);
  EXPECT_EQ(broadcast_period(std::nullopt, ControlMode::closed_loop, 10.0, 0.05), 1u);
  EXPECT_EQ(broadcast_period(std::nullopt, ControlMode::open_loop, 10.0, 0.01), 10u);
  EXPECT_EQ(broadcast_period(std::nullopt, ControlMode::open_loop, 100.0, 0.01), 1u);
  EXPECT_EQ(broadcast_period(Scenario{}), 1u) << "by default every control step";
  Scenario open_loop;
  open_loop.control.mode = ControlMode::open_loop;
  EXPECT_EQ(broadcast_period(open_loop), ranging_period(open_loop)) << "open_loop: with the UWB fixes";
  EXPECT_NEAR(Scenario{}.agent().broadcast_interval(), Scenario{}.sim.dt, 1e-15);
  // The horizon of a parent's accelerations: 1.5 broadcast periods, at least 1.5 UWB periods.
  Scenario slow;
  EXPECT_DOUBLE_EQ(slow.agent().parent_horizon(), 1.5 / slow.uwb.rate);
  slow.control.broadcast_rate = 100.0;
  EXPECT_DOUBLE_EQ(slow.agent().parent_horizon(), 1.5 / slow.uwb.rate);
  slow.control.broadcast_rate = 10.0;
  EXPECT_DOUBLE_EQ(slow.agent().parent_horizon(), 1.5 / 10.0);
  slow.control.broadcast_rate = 4.0;
  EXPECT_DOUBLE_EQ(slow.agent().parent_horizon(), 1.5 / 4.0);
}

// Gilbert–Elliott bursts (the lossy-link emulation's model, per sample) on a leader's states sent every
// control step: a spell of lost states is a gap of its length in time, which the follower rides out on
// its extrapolation while it is shorter than leader_timeout; it brakes exactly when its newest state is
// older than that. Bursts of 30 % loss, spells of 4 states on average.
TEST(RobotAgent, FollowerAtTheControlRateRidesOutBurstsShorterThanItsTimeoutWithoutBraking) {
  Scenario s = short_scenario();
  s.control.broadcast_rate = 1.0 / s.sim.dt;  // every control step
  const Plan plan = plan_scenario(s);
  const std::size_t left = index(plan, "left");
  const PlanReference reference(plan, left);
  RobotAgent agent = make_agent(s, plan, reference, left, initial_poses(plan)[left]);
  const double dt = s.sim.dt;
  const double timeout = s.control.parent_timeout;
  const double horizon = s.agent().parent_horizon();
  std::mt19937_64 random(3);
  std::bernoulli_distribution good_to_bad(0.107143);
  std::bernoulli_distribution bad_to_good(0.25);
  bool bad = false;
  double last_heard = 0.0;
  double longest = 0.0;
  std::size_t spells = 0;
  std::size_t gaps = 0;
  bool in_gap = false;
  VelocityCommand previous;
  for (int k = 0; k <= 3000; ++k) {
    const double t = k * dt;
    if (k > 0) agent.on_odometry(wheel_speeds(previous.v, previous.omega, s.robot.wheel_base), dt);
    const bool was_bad = bad;
    bad = bad ? !bad_to_good(random) : good_to_bad(random);
    spells += bad && !was_bad && k > 0 ? 1 : 0;
    if (k == 0 || !bad) {
      ASSERT_TRUE(agent.on_parent_state(planned_leader_state(plan, t)));
      last_heard = t;
    }
    const AgentOutput out = agent.act(t);
    previous = out.command;
    const double age = t - last_heard;
    longest = std::max(longest, age);
    EXPECT_EQ(out.status, age > timeout ? AgentStatus::parent_lost : AgentStatus::tracking) << "t = " << t;
    // A gap begins when the newest state is older than the horizon (0.15 s: 15 states lost in a row).
    gaps += !in_gap && age > horizon ? 1 : 0;
    in_gap = age > horizon;
  }
  std::cout << "[measured] 30 % bursts at 100 Hz: " << spells << " spells of lost states, " << gaps
            << " beyond the horizon, the longest without a state " << longest << " s\n";
  ASSERT_LT(longest, timeout) << "this draw's spells are all shorter than the timeout";
  EXPECT_GT(spells, 100u);
  EXPECT_GT(gaps, 0u);
  EXPECT_EQ(agent.gaps().count, gaps);
}

TEST(RobotAgent, FollowerWhoseLeaderFallsSilentBrakesWithinMaxDecelAndResumesOnAFreshState) {
  const Scenario s = short_scenario();
  const Plan plan = plan_scenario(s);
  const std::size_t left = index(plan, "left");
  const PlanReference reference(plan, left);
  RobotAgent agent = make_agent(s, plan, reference, left, initial_poses(plan)[left]);
  const double dt = s.sim.dt;
  constexpr int kBroadcastEvery = 10;  // 10 Hz
  constexpr int kSilentFrom = 1000;    // the leader's last state is at 10 s, at cruise speed
  const double timeout = s.control.parent_timeout;
  const double max_decel = s.control.max_decel;
  // The agent drives a perfect robot: its encoders read the wheel speeds it commanded.
  VelocityCommand previous;
  std::vector<AgentOutput> outputs;
  for (int k = 0; k <= 1500; ++k) {
    const double t = k * dt;
    if (k > 0) agent.on_odometry(wheel_speeds(previous.v, previous.omega, s.robot.wheel_base), dt);
    if (k % kBroadcastEvery == 0 && k <= kSilentFrom) {
      ASSERT_TRUE(agent.on_parent_state(planned_leader_state(plan, t)));
    }
    const AgentOutput out = agent.act(t);
    outputs.push_back(out);
    previous = out.command;
    ASSERT_TRUE(std::isfinite(out.command.v) && std::isfinite(out.command.omega)) << "t = " << t;
  }
  const double last_state = kSilentFrom * dt;
  // Tracking while the last state is fresh, and it was moving at cruise speed when the leader fell silent.
  const double speed_at_loss = outputs[kSilentFrom].command.v;
  EXPECT_GT(speed_at_loss, 0.5);
  std::size_t first_lost = 0;
  for (std::size_t k = 0; k < outputs.size(); ++k) {
    const double t = static_cast<double>(k) * dt;
    if (t - last_state < timeout - 1e-6) {
      EXPECT_EQ(outputs[k].status, AgentStatus::tracking) << "t = " << t;
    } else if (t - last_state > timeout + 1e-6) {
      EXPECT_EQ(outputs[k].status, AgentStatus::parent_lost) << "t = " << t;
      if (first_lost == 0) first_lost = k;
    }
  }
  ASSERT_GT(first_lost, 0u);
  // From the loss on: |v| never grows, falls by at most max_decel·dt a step, keeps the curvature, and
  // reaches exactly 0 as soon as braking at max_decel allows.
  const double braking_speed = std::abs(outputs[first_lost - 1].command.v);
  const double curvature = outputs[first_lost - 1].command.omega / outputs[first_lost - 1].command.v;
  std::size_t stopped = 0;
  for (std::size_t k = first_lost; k < outputs.size(); ++k) {
    const double before = std::abs(outputs[k - 1].command.v);
    const double now = std::abs(outputs[k].command.v);
    EXPECT_LE(now, before) << "k = " << k;
    EXPECT_LE(before - now, max_decel * dt * (1.0 + 1e-9)) << "k = " << k;
    if (now > 0.0) {
      EXPECT_NEAR(outputs[k].command.omega / outputs[k].command.v, curvature, 1e-9) << "k = " << k;
    } else {
      EXPECT_EQ(outputs[k].command.omega, 0.0) << "k = " << k;
      if (stopped == 0) stopped = k;
    }
  }
  ASSERT_GT(stopped, 0u) << "never came to a stop";
  const double braking_time = static_cast<double>(stopped - first_lost + 1) * dt;
  EXPECT_NEAR(braking_time, braking_speed / max_decel, dt + 1e-9);

  // A state older than the last one is refused; a fresh one resumes tracking toward the leader.
  EXPECT_FALSE(agent.on_parent_state(planned_leader_state(plan, last_state - 1.0)));
  EXPECT_EQ(agent.act(15.01).status, AgentStatus::parent_lost);
  ASSERT_TRUE(agent.on_parent_state(planned_leader_state(plan, 15.02)));
  const AgentOutput resumed = agent.act(15.02);
  EXPECT_EQ(resumed.status, AgentStatus::tracking);
  EXPECT_GT(resumed.command.v, 0.5);  // the reference is far ahead: drive after it
  const WheelSpeeds wheels = wheel_speeds(resumed.command.v, resumed.command.omega, s.robot.wheel_base);
  EXPECT_LE(std::max(std::abs(wheels.left), std::abs(wheels.right)), s.robot.max_wheel_speed + 1e-12);
  // Its reference is the formation's place behind the fresh state, not the stale one.
  const ReferenceState expected = follower_reference(15.02, extrapolate(planned_leader_state(plan, 15.02), 15.02),
                                                     plan.robots[left].offset, s.robot.wheel_base);
  EXPECT_NEAR(resumed.reference.x, expected.x, kRoundoff);
  EXPECT_NEAR(resumed.reference.y, expected.y, kRoundoff);
}

TEST(RobotAgent, FollowerReferenceIsItsOffsetBehindTheLastBroadcastExtrapolated) {
  const Scenario s = short_scenario();
  const Plan plan = plan_scenario(s);
  const std::size_t right = index(plan, "right");
  const PlanReference reference(plan, right);
  RobotAgent agent = make_agent(s, plan, reference, right, initial_poses(plan)[right]);
  // A leader state that is NOT on the plan: the follower must follow it anyway.
  const FrameBroadcast state{7.0, {3.0, -4.0, 0.9}, 0.8, 0.05, 0.0, 0.0};
  ASSERT_TRUE(agent.on_parent_state(state));
  for (const double t : {7.0, 7.05, 7.3}) {
    const AgentOutput out = agent.act(t);
    const FrameMotion frame = extrapolate(state, t);
    const Eigen::Vector2d offset = plan.robots[right].offset;
    const Eigen::Vector2d place = frame.position + Eigen::Rotation2Dd(frame.heading) * offset;
    EXPECT_NEAR(out.reference.x, place.x(), kRoundoff) << "t = " << t;
    EXPECT_NEAR(out.reference.y, place.y(), kRoundoff) << "t = " << t;
    EXPECT_EQ(out.status, AgentStatus::tracking);
  }
}

}  // namespace
}  // namespace formation
