// Feasibility and automatic time scaling: limits that a plan breaks are found and refused
// with the robot, the time and the limit; leader.time_scaling auto brings a plan within the wheel
// limits without breaking the leader's acceleration limit; a reversing follower stays a refusal; the
// closest approach and robot.min_separation; the example scenarios. Checked against brute-force passes
// over the sampled states and closed forms of the speed profile, not against the planner's own numbers.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/core/same_bits.hpp"
#include "formation/core/validation.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"
#include "formation/planning/velocity_profile.hpp"
#include "support/sampled_plan.hpp"
#include "support/scenarios.hpp"

namespace formation {
namespace {

constexpr double kLimitTolerance = 1e-9;  // m/s or m/s²: find_violations' own hair of tolerance
constexpr double kAccelTolerance = 1e-9;  // m/s²: the leader's |Δv/Δt| against leader.max_accel
constexpr double kPlanDt = 0.05;          // s
constexpr double kPassTolerance = 1e-9;   // m, m/s: the plan's pass (PassSampler) against exact references

// This file is tests/planning/test_time_scaling.cpp; the examples are at the project's root.
const std::filesystem::path kExamples = std::filesystem::path(FORMATION_SOURCE_DIR) / "examples";

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

std::string all_refusals(const Plan& plan) {
  std::string text;
  for (const std::string& reason : plan.refusals()) text += reason + "\n";
  return text;
}

// No robot's reference breaks a limit (what Plan::feasible() was; the separation is not looked at).
bool every_robot_feasible(const Plan& plan) {
  return std::all_of(plan.robots.begin(), plan.robots.end(), [](const RobotPlan& r) { return r.feasible(); });
}

const Violation* find_kind(const RobotPlan& robot, ViolationKind kind) {
  for (const Violation& v : robot.violations) {
    if (v.kind == kind) return &v;
  }
  return nullptr;
}

// The worst wheel speed and wheel acceleration of any robot, by a pass over the samples.
struct WheelExtremes {
  double speed{0.0};
  double accel{0.0};
};

WheelExtremes wheel_extremes(const Plan& plan) {
  WheelExtremes worst;
  for (const SampledRobot& robot : sample_plan(plan)) {
    const std::vector<ReferenceState>& states = robot.states;
    for (std::size_t k = 0; k < states.size(); ++k) {
      worst.speed = std::max(worst.speed, largest_wheel_speed(states[k]));
      if (k == 0) continue;
      const double dt = states[k].t - states[k - 1].t;
      worst.accel = std::max({worst.accel, std::abs(states[k].v_left - states[k - 1].v_left) / dt,
                              std::abs(states[k].v_right - states[k - 1].v_right) / dt});
    }
  }
  return worst;
}

// The leader's states at the plan's samples.
std::vector<ReferenceState> leader_states(const Plan& plan) {
  std::vector<ReferenceState> states;
  for (std::size_t k = 0; k < plan.times.size(); ++k) states.push_back(reference_at(plan, 0, plan.times[k]));
  return states;
}

// The leader's largest |Δv/Δt| between successive samples.
double leader_max_accel(const Plan& plan) {
  const std::vector<ReferenceState> states = leader_states(plan);
  double worst = 0.0;
  for (std::size_t k = 1; k < states.size(); ++k) {
    worst = std::max(worst, std::abs(states[k].v - states[k - 1].v) / (states[k].t - states[k - 1].t));
  }
  return worst;
}

// Every property a time-scaled plan must have.
void expect_within_limits_after_scaling(const Plan& plan, const std::string& label) {
  const PlanningParams& params = plan.params;
  EXPECT_TRUE(plan.time_scaling.applied) << label;
  EXPECT_GT(plan.leader.duration(), plan.time_scaling.original_duration_s) << label;
  EXPECT_EQ(plan.profile().kind(), ProfileKind::time_scaled) << label;
  for (const RobotPlan& robot : plan.robots) {
    EXPECT_EQ(find_kind(robot, ViolationKind::wheel_speed), nullptr) << label << " " << robot.name;
    EXPECT_EQ(find_kind(robot, ViolationKind::wheel_accel), nullptr) << label << " " << robot.name;
  }
  const WheelExtremes worst = wheel_extremes(plan);
  EXPECT_LE(worst.speed, params.robot.max_wheel_speed + kLimitTolerance) << label;
  EXPECT_LE(worst.accel, params.robot.max_wheel_accel + kLimitTolerance) << label;
  EXPECT_LE(leader_max_accel(plan), params.leader.max_accel + kAccelTolerance) << label;
  const std::vector<ReferenceState> leader = leader_states(plan);
  double s_previous = -1.0;
  for (const ReferenceState& state : leader) {
    EXPECT_GE(state.v, 0.0) << label;
    EXPECT_LE(state.v, params.leader.max_speed + 1e-12) << label;
    EXPECT_LE(std::abs(state.accel), params.leader.max_accel + 1e-12) << label;
    const double s = plan.profile().at(state.t).s;
    EXPECT_GE(s, s_previous) << label;
    s_previous = s;
  }
  EXPECT_NEAR(s_previous, plan.leader.arc().length(), 1e-9) << label;
  EXPECT_NEAR(leader.back().v, 0.0, 1e-12) << label;
}

// ---------------------------------------------------------------------------------------------------
// find_violations and wheel_accelerations on hand-made states with known answers.

ReferenceState state_at(double t, double v, double omega, double wheel_base = 0.5) {
  ReferenceState s;
  s.t = t;
  s.v = v;
  s.omega = omega;
  s.v_left = v - omega * wheel_base / 2.0;
  s.v_right = v + omega * wheel_base / 2.0;
  return s;
}

// A violation's first and worst samples, each as (time s, value); times exact to 1e-12, values to `tolerance`.
void expect_first_and_worst(const Violation& violation, std::pair<double, double> first,
                            std::pair<double, double> worst, double tolerance) {
  EXPECT_NEAR(violation.first_time_s, first.first, 1e-12);
  EXPECT_NEAR(violation.first_value, first.second, tolerance);
  EXPECT_NEAR(violation.worst_time_s, worst.first, 1e-12);
  EXPECT_NEAR(violation.worst_value, worst.second, tolerance);
}

TEST(FindViolations, ReportsFirstAndWorstOfEachKind) {
  // Wheel speeds rise as a tent in v, a reverse dip later, and one abrupt jump in the wheel speeds.
  std::vector<ReferenceState> states;
  for (int k = 0; k <= 40; ++k) {
    const double t = 0.1 * k;
    double v = k <= 10 ? 0.2 * k : std::max(0.0, 4.0 - 0.2 * k);  // peak 2.0 at k = 10
    if (k == 30) v = -0.3;
    if (k == 31) v = -0.5;
    if (k == 32) v = -0.1;
    states.push_back(state_at(t, v, 0.0));
  }
  RobotParams robot;
  robot.max_wheel_speed = 1.5;
  robot.max_wheel_accel = 2.5;
  const std::vector<Violation> violations = find_violations(states, robot);
  const auto get = [&](ViolationKind kind) -> const Violation* {
    for (const Violation& v : violations) {
      if (v.kind == kind) return &v;
    }
    return nullptr;
  };
  // Wheel speed: above 1.5 first at k = 8 (1.6), worst at k = 10 (2.0).
  const Violation* speed = get(ViolationKind::wheel_speed);
  ASSERT_NE(speed, nullptr);
  expect_first_and_worst(*speed, {0.8, 1.6}, {1.0, 2.0}, 1e-12);
  EXPECT_EQ(speed->limit, 1.5);
  // Reverse: first at k = 30, worst at k = 31.
  const Violation* reverse = get(ViolationKind::reverse);
  ASSERT_NE(reverse, nullptr);
  expect_first_and_worst(*reverse, {3.0, -0.3}, {3.1, -0.5}, 1e-12);
  // Wheel acceleration: the ramp is 2 m/s², under the limit; the dip jumps by 0.3/0.1 = 3 m/s² at k = 30
  // (from 0 at k = 29... v(29) = 4 − 5.8 < 0 → 0), then 2 at k = 31, then 4 at k = 32, then 1 at k = 33.
  const Violation* accel = get(ViolationKind::wheel_accel);
  ASSERT_NE(accel, nullptr);
  expect_first_and_worst(*accel, {3.0, 3.0}, {3.2, 4.0}, 1e-9);
  EXPECT_EQ(accel->limit, 2.5);
  EXPECT_TRUE(contains(accel->describe("bravo"), "bravo"));
  EXPECT_TRUE(contains(accel->describe("bravo"), "robot.max_wheel_accel 2.5"));
  EXPECT_TRUE(contains(speed->describe("bravo"), "robot.max_wheel_speed 1.5"));
  EXPECT_TRUE(contains(speed->describe("bravo"), "t = 0.8"));
  EXPECT_TRUE(contains(reverse->describe("bravo"), "reverse"));
  // Exactly at the limit is within it.
  RobotParams exact = robot;
  exact.max_wheel_speed = 2.0;
  exact.max_wheel_accel = 4.0;
  const std::vector<Violation> at_limit = find_violations(states, exact);
  ASSERT_EQ(at_limit.size(), 1U);
  EXPECT_EQ(at_limit[0].kind, ViolationKind::reverse);
}

TEST(WheelAccelerations, AreTheDifferencesOfSuccessiveWheelSpeeds) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> speed(-1.0, 2.0);
  std::vector<ReferenceState> states;
  double t = 0.0;
  for (int k = 0; k < 50; ++k) {
    states.push_back(state_at(t, speed(rng), speed(rng)));
    t += 0.01 + 0.001 * k;  // uneven steps
  }
  const auto accelerations = wheel_accelerations(states);
  ASSERT_EQ(accelerations.size(), states.size());
  EXPECT_EQ(accelerations[0].left, 0.0);
  EXPECT_EQ(accelerations[0].right, 0.0);
  for (std::size_t k = 1; k < states.size(); ++k) {
    const double dt = states[k].t - states[k - 1].t;
    EXPECT_NEAR(accelerations[k].left, (states[k].v_left - states[k - 1].v_left) / dt, 1e-9);
    EXPECT_NEAR(accelerations[k].right, (states[k].v_right - states[k - 1].v_right) / dt, 1e-9);
  }
}

// ---------------------------------------------------------------------------------------------------
// The time-scaled speed profile against closed forms.

TEST(TimeScaledProfile, UnderAConstantLimitIsTheTrapezoid) {
  const double length = 50.0;
  const double v_max = 1.0;
  const double a_max = 0.25;
  std::vector<double> grid;
  for (int i = 0; i <= 5000; ++i) grid.push_back(length * i / 5000.0);
  const MotionProfile scaled = MotionProfile::time_scaled(grid, std::vector<double>(grid.size(), v_max), a_max);
  const MotionProfile trapezoid = MotionProfile::trapezoidal(length, v_max, a_max);
  // Closed form: t = L/V + V/a = 54 s.
  EXPECT_NEAR(trapezoid.duration(), 54.0, 1e-12);
  EXPECT_NEAR(scaled.duration(), 54.0, 1e-6);
  for (int i = 0; i <= 100; ++i) {
    const double t = scaled.duration() * i / 100.0;
    EXPECT_NEAR(scaled.at(t).s, trapezoid.at(t).s, 1e-4) << t;
    EXPECT_NEAR(scaled.at(t).v, trapezoid.at(t).v, 1e-4) << t;
    EXPECT_LE(std::abs(scaled.at(t).a), a_max + 1e-12) << t;
    EXPECT_NEAR(scaled.time_at(scaled.at(t).s), t, 1e-6) << t;
  }
}

TEST(TimeScaledProfile, SlowsDownForANotchWithinTheAccelerationLimit) {
  // V = 1 m/s except 0.4 m/s over s ∈ [40, 60] m; a = 0.5 m/s². Closed form, phase by phase:
  // accelerate 0 → 1 (1 m, 2 s); cruise; brake 1 → 0.4 (0.84 m, 1.2 s) ending at s = 40; 20 m at 0.4
  // (50 s); accelerate 0.4 → 1 (0.84 m, 1.2 s); cruise; brake to 0 at s = 100 (1 m, 2 s).
  const double a = 0.5;
  std::vector<double> grid;
  std::vector<double> limit;
  for (int i = 0; i <= 10000; ++i) {
    const double s = 100.0 * i / 10000.0;
    grid.push_back(s);
    limit.push_back(s >= 40.0 - 1e-9 && s <= 60.0 + 1e-9 ? 0.4 : 1.0);
  }
  const MotionProfile profile = MotionProfile::time_scaled(grid, limit, a);
  const double cruise1 = (40.0 - 1.0 - 0.84) / 1.0;
  const double cruise2 = (100.0 - 60.0 - 0.84 - 1.0) / 1.0;
  const double expected = 2.0 + cruise1 + 1.2 + 50.0 + 1.2 + cruise2 + 2.0;
  EXPECT_NEAR(profile.duration(), expected, 1e-3);
  EXPECT_NEAR(profile.peak_speed(), 1.0, 1e-12);
  for (int i = 0; i <= 2000; ++i) {
    const double t = profile.duration() * i / 2000.0;
    const ProfileSample sample = profile.at(t);
    EXPECT_LE(std::abs(sample.a), a + 1e-12);
    if (sample.s > 40.0 + 1e-3 && sample.s < 60.0 - 1e-3) {
      EXPECT_LE(sample.v, 0.4 + 1e-9) << "s = " << sample.s;
    }
  }
}

// ---------------------------------------------------------------------------------------------------
// The default scenario with slower wheels: infeasible as planned, feasible once scaled.

Scenario slow_wheels_scenario(TimeScaling scaling) {
  Scenario scenario;
  scenario.robot.max_wheel_speed = 1.2;
  scenario.leader.time_scaling = scaling;
  scenario.sim.dt = kPlanDt;
  return scenario;
}

TEST(TimeScaling, InfeasiblePlanIsRefusedNamingRobotTimeAndLimit) {
  const Plan plan = plan_scenario(slow_wheels_scenario(TimeScaling::none));
  EXPECT_FALSE(every_robot_feasible(plan));
  EXPECT_FALSE(plan.time_scaling.applied);
  const std::vector<std::string> refusals = plan.refusals();
  ASSERT_FALSE(refusals.empty());
  // Brute force: which robots exceed 1.2 m/s on a wheel, from when, and how badly.
  bool any = false;
  const std::vector<SampledRobot> samples = sample_plan(plan);
  for (std::size_t r = 0; r < plan.robots.size(); ++r) {
    const RobotPlan& robot = plan.robots[r];
    const WheelSpeedScan scan = scan_wheel_speeds(samples[r].states, 1.2 + kLimitTolerance);
    const Violation* violation = find_kind(robot, ViolationKind::wheel_speed);
    if (scan.first_time < 0.0) {
      EXPECT_EQ(violation, nullptr) << robot.name;
      continue;
    }
    any = true;
    ASSERT_NE(violation, nullptr) << robot.name;
    EXPECT_EQ(violation->first_time_s, scan.first_time) << robot.name;
    EXPECT_NEAR(violation->worst_value, scan.worst, kPassTolerance) << robot.name;
    EXPECT_EQ(violation->worst_time_s, scan.worst_time) << robot.name;
    EXPECT_EQ(violation->limit, 1.2);
    const std::string expected_start = robot.name + ": wheel speed ";
    const auto named = std::find_if(refusals.begin(), refusals.end(),
                                    [&](const std::string& r) { return r.rfind(expected_start, 0) == 0; });
    ASSERT_NE(named, refusals.end()) << all_refusals(plan);
    EXPECT_TRUE(contains(*named, "robot.max_wheel_speed 1.2 m/s")) << *named;
    EXPECT_TRUE(contains(*named, "t = " + format_value(scan.first_time) + " s")) << *named;
  }
  EXPECT_TRUE(any) << "the default scenario should need more than 1.2 m/s on some wheel";
}

TEST(TimeScaling, AutoBringsThePlanWithinEveryLimit) {
  const Plan original = plan_scenario(slow_wheels_scenario(TimeScaling::none));
  const Plan plan = plan_scenario(slow_wheels_scenario(TimeScaling::automatic));
  expect_within_limits_after_scaling(plan, "default scenario, max_wheel_speed 1.2");
  EXPECT_TRUE(every_robot_feasible(plan)) << all_refusals(plan);
  EXPECT_TRUE(plan.refusals().empty()) << all_refusals(plan);
  EXPECT_EQ(plan.time_scaling.original_duration_s, original.leader.duration());
  // Same path, so the same end pose, reached later.
  EXPECT_EQ(plan.leader.arc().length(), original.leader.arc().length());
  EXPECT_NEAR(leader_states(plan).back().x, leader_states(original).back().x, 1e-9);
  EXPECT_NEAR(leader_states(plan).back().y, leader_states(original).back().y, 1e-9);
  const WheelExtremes worst = wheel_extremes(plan);
  std::cout << "default, max_wheel_speed 1.2: " << original.leader.duration() << " s -> " << plan.leader.duration()
            << " s (+" << plan.leader.duration() - original.leader.duration() << " s) in "
            << plan.time_scaling.iterations << " iterations; max wheel speed " << worst.speed << " (was "
            << wheel_extremes(original).speed << "), max wheel accel " << worst.accel << ", leader max |dv/dt| "
            << leader_max_accel(plan) << "\n";
  // A feasible plan is left alone by auto.
  Scenario feasible = slow_wheels_scenario(TimeScaling::automatic);
  feasible.robot.max_wheel_speed = 2.5;
  const Plan untouched = plan_scenario(feasible);
  EXPECT_FALSE(untouched.time_scaling.applied);
  EXPECT_EQ(untouched.profile().kind(), ProfileKind::trapezoidal);
}

// A tight Hermite U-turn (20 m across, a triangle of side 6 m) at up to 2 m/s: the outer follower's
// wheels would need more than 2.5 m/s in the turn.
Scenario tight_turn_scenario(TimeScaling scaling) {
  Scenario scenario;
  scenario.leader.start = {0.0, 0.0, 0.0};
  scenario.leader.goal = {0.0, 20.0, std::numbers::pi};
  scenario.leader.path = PathKind::hermite;
  scenario.leader.max_speed = 2.0;
  scenario.leader.max_accel = 0.5;
  scenario.leader.time_scaling = scaling;
  scenario.formation.side = 6.0;
  scenario.sim.dt = kPlanDt;
  return scenario;
}

// The paper's Fig. 6 headings on a Hermite path (a loop) at up to 2 m/s.
Scenario fig6_scenario(TimeScaling scaling) {
  Scenario scenario;
  scenario.leader.start = {0.0, 0.0, deg_to_rad(130.0)};
  scenario.leader.goal = {100.0, 40.0, deg_to_rad(80.0)};
  scenario.leader.path = PathKind::hermite;
  scenario.leader.max_speed = 2.0;
  scenario.leader.time_scaling = scaling;
  scenario.formation.side = 4.0;
  scenario.sim.dt = kPlanDt;
  return scenario;
}

TEST(TimeScaling, TightHermiteTurnIsRefusedThenScaled) {
  const Plan refused = plan_scenario(tight_turn_scenario(TimeScaling::none));
  ASSERT_FALSE(refused.refusals().empty());
  for (const std::string& reason : refused.refusals()) {
    EXPECT_TRUE(contains(reason, "left: ") || contains(reason, "right: ") || contains(reason, "leader: ")) << reason;
    EXPECT_TRUE(contains(reason, "robot.max_wheel_speed 2.5 m/s")) << reason;
    EXPECT_TRUE(contains(reason, " t = ")) << reason;
  }
  const Plan plan = plan_scenario(tight_turn_scenario(TimeScaling::automatic));
  expect_within_limits_after_scaling(plan, "hermite U-turn");
  EXPECT_TRUE(plan.refusals().empty()) << all_refusals(plan);
  std::cout << "hermite U-turn, side 6, 2 m/s: " << plan.time_scaling.original_duration_s << " s -> "
            << plan.leader.duration() << " s; max wheel speed " << wheel_extremes(refused).speed << " -> "
            << wheel_extremes(plan).speed << ", max wheel accel " << wheel_extremes(refused).accel << " -> "
            << wheel_extremes(plan).accel << "\n";
}

TEST(TimeScaling, WheelAccelerationLimitAloneIsFixedByScaling) {
  // Wheels fast enough but an acceleration limit at 60 % of the worst wheel acceleration the plan needs:
  // on a curve the wheel acceleration grows with v², at the ends with the leader's acceleration.
  Scenario scenario = fig6_scenario(TimeScaling::none);
  scenario.robot.max_wheel_speed = 10.0;
  scenario.robot.max_wheel_accel = 100.0;
  const double needed = wheel_extremes(plan_scenario(scenario)).accel;
  scenario.robot.max_wheel_accel = 0.6 * needed;
  const Plan refused = plan_scenario(scenario);
  bool accel_refused = false;
  for (const RobotPlan& robot : refused.robots) {
    EXPECT_EQ(find_kind(robot, ViolationKind::wheel_speed), nullptr) << robot.name;
    if (const Violation* v = find_kind(robot, ViolationKind::wheel_accel)) {
      accel_refused = true;
      EXPECT_TRUE(contains(all_refusals(refused), robot.name + ": wheel acceleration ")) << all_refusals(refused);
      EXPECT_GT(v->worst_value, scenario.robot.max_wheel_accel);
    }
  }
  ASSERT_TRUE(accel_refused) << "expected a wheel acceleration violation";
  EXPECT_TRUE(contains(all_refusals(refused),
                       "robot.max_wheel_accel " + format_value(scenario.robot.max_wheel_accel) + " m/s^2"))
      << all_refusals(refused);
  scenario.leader.time_scaling = TimeScaling::automatic;
  const Plan plan = plan_scenario(scenario);
  expect_within_limits_after_scaling(plan, "wheel acceleration limit 0.6 x needed");
  EXPECT_TRUE(plan.refusals().empty()) << all_refusals(plan);
}

TEST(TimeScaling, BreachFromTheLeadersOwnAccelerationIsFixedByLoweringIt) {
  // A straight column: every wheel accelerates exactly as the leader does, at any speed, so only a
  // lower acceleration can bring it within the limit. The fastest such plan is the trapezoid at the
  // wheel limit; scaling aims 3 % below each limit, so it may be a few per cent slower, never faster.
  Scenario scenario = test_support::leg_to({60.0, 0.0, 0.0}, FormationShape::column, 3, 2.0);
  scenario.leader.path = PathKind::hermite;
  scenario.leader.max_speed = 1.5;
  scenario.leader.max_accel = 1.0;
  scenario.robot.max_wheel_accel = 0.4;
  scenario.sim.dt = kPlanDt;
  const Plan refused = plan_scenario(scenario);
  EXPECT_TRUE(contains(all_refusals(refused), "robot.max_wheel_accel 0.4 m/s^2")) << all_refusals(refused);
  scenario.leader.time_scaling = TimeScaling::automatic;
  const Plan plan = plan_scenario(scenario);
  expect_within_limits_after_scaling(plan, "straight column, wheel accel 0.4 < leader accel 1");
  EXPECT_TRUE(plan.refusals().empty()) << all_refusals(plan);
  EXPECT_LE(leader_max_accel(plan), 0.4 + kAccelTolerance);
  const MotionProfile at_limit = MotionProfile::trapezoidal(60.0, 1.5, 0.4);
  EXPECT_GE(plan.leader.duration(), at_limit.duration() - 1e-9);
  EXPECT_LE(plan.leader.duration(), at_limit.duration() * 1.05);
  std::cout << "straight column, wheel accel limit 0.4: " << plan.time_scaling.original_duration_s << " s -> "
            << plan.leader.duration() << " s (trapezoid at 0.4 m/s^2: " << at_limit.duration() << " s) in "
            << plan.time_scaling.iterations << " iterations\n";
}

TEST(TimeScaling, ReversingFollowerCannotBeFixedAndStaysARefusal) {
  // A follower beside the leader, farther out than the tightest turning radius on the inside of the
  // turn: its speed v_L·(1 − κ·y) is negative wherever κ·y > 1, at any leader speed.
  int reversing = 0;
  for (const double lateral : {-8.0, 8.0}) {
    Scenario scenario = fig6_scenario(TimeScaling::none);
    scenario.formation.shape = FormationShape::custom;
    scenario.formation.followers = {{"wide", {0.0, lateral}, "leader"}};
    const Plan plan = plan_scenario(scenario);
    // Brute force from the leader's states alone.
    double first = -1.0;
    for (const ReferenceState& s : leader_states(plan)) {
      if (s.v * (1.0 - s.curvature * lateral) < -kLimitTolerance) {
        first = s.t;
        break;
      }
    }
    const RobotPlan& wide = plan.robots.at(plan.index_of("wide").value());
    const Violation* reverse = find_kind(wide, ViolationKind::reverse);
    if (first < 0.0) {
      EXPECT_EQ(reverse, nullptr) << "lateral " << lateral;
      continue;
    }
    ASSERT_NE(reverse, nullptr) << "lateral " << lateral;
    ++reversing;
    EXPECT_NEAR(reverse->first_time_s, first, 1e-12) << "lateral " << lateral;
    scenario.leader.time_scaling = TimeScaling::automatic;
    const Plan scaled = plan_scenario(scenario);
    EXPECT_FALSE(every_robot_feasible(scaled));
    const std::string reasons = all_refusals(scaled);
    EXPECT_TRUE(contains(reasons, "wide: would have to reverse")) << reasons;
    EXPECT_TRUE(contains(reasons, "t = ")) << reasons;
    std::cout << "reverse (lateral " << lateral << " m) after scaling: " << reasons;
  }
  EXPECT_GT(reversing, 0) << "neither side reverses: the case tests nothing";
}

// ---------------------------------------------------------------------------------------------------
// Safety: closest approach and robot.min_separation.

// A tree whose distances change in the turns: a column of two behind the leader and a robot to its side.
Scenario swinging_tree() {
  Scenario scenario = test_support::curvy(kPlanDt);
  scenario.formation.shape = FormationShape::custom;
  scenario.formation.followers = {
      {"side", {-6.0, 2.5}, "leader"}, {"second", {-3.0, 0.0}, "leader"}, {"third", {-3.0, 0.0}, "second"}};
  return scenario;
}

// The closest approach by checking every pair at every sample of sample_plan (O(N²·T)): the smallest
// distance, std::hypot(xa − xb, ya − yb) with a before b in plan order; of equal distances the pair first
// in plan order, then the earliest time.
// `ties`, when given, counts the (pair, sample)s at exactly the closest distance.
// Every pair at every sample, except that the leader and its direct followers (one rigid frame, whose
// distances cannot change) are compared at the first sample only, as closest_approach documents.
Separation brute_force_closest(const Plan& plan, std::size_t* ties = nullptr) {
  const std::vector<SampledRobot> samples = sample_plan(plan);
  const auto rigid = [&](std::size_t r) { return plan.robots[r].parent_index.value_or(0) == 0; };
  std::size_t equal = 0;
  Separation best{"", "", 0.0, std::numeric_limits<double>::infinity()};
  std::optional<std::pair<std::size_t, std::size_t>> best_pair;
  for (std::size_t k = 0; k < plan.times.size(); ++k) {
    for (std::size_t a = 0; a < plan.robots.size(); ++a) {
      for (std::size_t b = a + 1; b < plan.robots.size(); ++b) {
        if (k > 0 && rigid(a) && rigid(b)) continue;
        const ReferenceState& p = samples[a].states[k];
        const ReferenceState& q = samples[b].states[k];
        const double d = std::hypot(p.x - q.x, p.y - q.y);
        // Times come in order, so a later sample never wins a tie of the same pair.
        if (d < best.distance_m) equal = 0;
        if (d <= best.distance_m) ++equal;
        if (d < best.distance_m || (d == best.distance_m && best_pair && std::pair{a, b} < *best_pair)) {
          best = {plan.robots[a].name, plan.robots[b].name, plan.times[k], d};
          best_pair = std::pair{a, b};
        }
      }
    }
  }
  if (ties) *ties = equal;
  return best;
}

void expect_closest_is_the_brute_force_one(const Plan& plan, const std::string& label) {
  std::size_t ties = 0;
  const Separation brute = brute_force_closest(plan, &ties);
  std::cout << label << ": closest " << brute.a << "-" << brute.b << " " << format_value(brute.distance_m)
            << " m at t = " << format_value(brute.time_s) << " s, " << ties
            << " (pair, sample)s at exactly that distance\n";
  const Separation fast = closest_approach(plan);
  ASSERT_TRUE(std::isfinite(brute.distance_m)) << label;
  EXPECT_EQ(fast.a, brute.a) << label;
  EXPECT_EQ(fast.b, brute.b) << label;
  EXPECT_TRUE(same_bits(fast.time_s, brute.time_s))
      << label << ": t = " << std::setprecision(17) << fast.time_s << " vs " << brute.time_s;
  EXPECT_TRUE(same_bits(fast.distance_m, brute.distance_m))
      << label << ": " << std::setprecision(17) << fast.distance_m << " m vs " << brute.distance_m << " m";
  // The plan's own closest approach, from its pass (PassSampler), is as close to within its rounding; of pairs
  // and times at distances that close it may name another, at which the exact references are that close too.
  EXPECT_NEAR(plan.closest.distance_m, brute.distance_m, kPassTolerance) << label;
  const auto index = [&](const std::string& name) { return *plan.index_of(name); };
  const ReferenceState a = reference_at(plan, index(plan.closest.a), plan.closest.time_s);
  const ReferenceState b = reference_at(plan, index(plan.closest.b), plan.closest.time_s);
  EXPECT_NEAR(std::hypot(a.x - b.x, a.y - b.y), brute.distance_m, kPassTolerance) << label;
}

// A random custom formation of 2 to 12 followers, some following other followers (at most three deep, so
// that the brute force stays quick), on a random cubic or hermite path.
PlanningParams random_formation(std::mt19937_64& rng, PathKind path) {
  std::uniform_int_distribution<int> followers(2, 12);
  std::uniform_real_distribution<double> behind(-8.0, -0.5);
  std::uniform_real_distribution<double> beside(-6.0, 6.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> distance(40.0, 60.0);
  std::uniform_real_distribution<double> lateral(-15.0, 15.0);
  std::uniform_real_distribution<double> heading(-deg_to_rad(40.0), deg_to_rad(40.0));
  PlanningParams params;
  params.dt = 0.1;
  params.leader.path = path;
  params.leader.start = {0.0, 0.0, heading(rng)};
  params.leader.goal = {distance(rng), lateral(rng), heading(rng)};
  params.leader.max_speed = 1.5;
  params.leader.max_accel = 0.5;
  params.formation.shape = FormationShape::custom;
  const int count = followers(rng);
  std::vector<std::size_t> depth;  // of each follower so far
  for (int i = 0; i < count; ++i) {
    std::string parent(kLeaderName);
    std::size_t parent_depth = 0;
    if (i > 0 && unit(rng) < 0.4) {
      const auto j = std::uniform_int_distribution<std::size_t>(0, static_cast<std::size_t>(i - 1))(rng);
      if (depth[j] < 3) {
        parent = "f" + std::to_string(j);
        parent_depth = depth[j];
      }
    }
    depth.push_back(parent_depth + 1);
    params.formation.followers.push_back({"f" + std::to_string(i), {behind(rng), beside(rng)}, parent});
  }
  return params;
}

TEST(ClosestApproach, OfRandomFormationsIsExactlyTheBruteForceOne) {
  std::mt19937_64 rng(20240611);
  int trees = 0;
  for (int trial = 0; trial < 16; ++trial) {
    const PathKind path = trial % 2 == 0 ? PathKind::cubic : PathKind::hermite;
    const PlanningParams params = random_formation(rng, path);
    const Plan plan = make_plan(params);
    std::size_t deepest = 0;
    for (std::size_t r = 0; r < plan.robots.size(); ++r) deepest = std::max(deepest, plan.depth_of(r));
    if (deepest > 1) ++trees;
    expect_closest_is_the_brute_force_one(plan, "trial " + std::to_string(trial) + " (" + to_string(path) + ", " +
                                                    std::to_string(plan.robots.size()) + " robots)");
  }
  EXPECT_GE(trees, 6) << "the draws should include followers of followers";
}

TEST(ClosestApproach, OfAGridOfThirtyIsExactlyTheBruteForceOne) {
  // A rigid grid: every neighbour is `spacing` away at every sample up to rounding, so the answer hangs on
  // the last bits of the distances and on the rule for ties.
  for (const PathKind path : {PathKind::cubic, PathKind::hermite}) {
    PlanningParams params;
    params.dt = 0.1;
    params.leader.path = path;
    params.leader.goal = {60.0, 20.0, deg_to_rad(40.0)};
    params.formation.shape = FormationShape::grid;
    params.formation.count = 29;
    params.formation.columns = 5;
    params.formation.spacing = 2.0;
    const Plan plan = make_plan(params);
    ASSERT_EQ(plan.robots.size(), 30U);
    expect_closest_is_the_brute_force_one(plan, "grid of 30, " + to_string(path));
    EXPECT_NEAR(plan.closest.distance_m, 2.0, 1e-9);
  }
  // A column on a straight path along x: at t = 0 every neighbour is exactly 2 m away (the positions are
  // multiples of 2), a tie of four pairs that only the order rule settles, unless rounding later brings a
  // pair closer by an ulp.
  PlanningParams straight;
  straight.dt = 0.25;
  straight.leader.path = PathKind::hermite;
  straight.leader.start = {0.0, 0.0, 0.0};
  straight.leader.goal = {40.0, 0.0, 0.0};
  straight.formation.shape = FormationShape::column;
  straight.formation.count = 4;
  straight.formation.spacing = 2.0;
  const Plan column = make_plan(straight);
  expect_closest_is_the_brute_force_one(column, "straight column");
  EXPECT_NEAR(column.closest.distance_m, 2.0, 1e-9);
}

TEST(ClosestApproach, OfAPlanAgreesWithABruteForcePass) {
  const Plan plan = plan_scenario(swinging_tree());
  const Separation brute = brute_force_closest(plan);
  ASSERT_TRUE(std::isfinite(plan.closest.distance_m));
  EXPECT_NEAR(plan.closest.distance_m, brute.distance_m, 1e-12);
  EXPECT_NEAR(plan.closest.time_s, brute.time_s, 1e-12);
  EXPECT_TRUE((plan.closest.a == brute.a && plan.closest.b == brute.b) ||
              (plan.closest.a == brute.b && plan.closest.b == brute.a))
      << plan.closest.a << "/" << plan.closest.b << " vs " << brute.a << "/" << brute.b;
  // The closest approach happens in a turn, not at the start: the tree's third robot swings toward "side".
  const double initial = (Eigen::Vector2d(-6.0, 2.5) - Eigen::Vector2d(-6.0, 0.0)).norm();
  EXPECT_GT(plan.closest.time_s, 0.0);
  EXPECT_LT(plan.closest.distance_m, initial - 0.05);
  std::cout << "swinging tree: closest " << plan.closest.a << "-" << plan.closest.b << " " << plan.closest.distance_m
            << " m at t = " << plan.closest.time_s << " s (start " << initial << " m)\n";
}

TEST(MinSeparation, CustomFormationTooCloseIsRefusedNamingThePairAndTheTime) {
  Scenario scenario = swinging_tree();
  scenario.formation.followers = {{"near", {-3.0, 0.4}, "leader"}, {"far", {-3.0, -0.4}, "leader"}};
  const Plan plan = plan_scenario(scenario);
  EXPECT_TRUE(every_robot_feasible(plan));  // every wheel is within its limits; the separation is what is refused
  const std::vector<std::string> refusals = plan.refusals();
  ASSERT_EQ(refusals.size(), 1U) << all_refusals(plan);
  const Separation brute = brute_force_closest(plan);
  EXPECT_NEAR(brute.distance_m, 0.8, 1e-9);
  EXPECT_TRUE(contains(refusals[0], "near")) << refusals[0];
  EXPECT_TRUE(contains(refusals[0], "far")) << refusals[0];
  EXPECT_TRUE(contains(refusals[0], "robot.min_separation 1 m")) << refusals[0];
  EXPECT_TRUE(contains(refusals[0], "t = " + format_value(brute.time_s) + " s")) << refusals[0];
  EXPECT_TRUE(contains(refusals[0], "within 0.8")) << refusals[0];
  // Allowed once the limit is below their distance.
  scenario.robot.min_separation = 0.75;
  EXPECT_TRUE(plan_scenario(scenario).refusals().empty());
}

TEST(MinSeparation, ApproachDuringATurnIsRefusedAtItsTime) {
  Scenario scenario = swinging_tree();
  const Plan free = plan_scenario(scenario);
  const Separation brute = brute_force_closest(free);
  // A limit between the closest approach and every distance at the start.
  scenario.robot.min_separation = brute.distance_m + 0.01;
  ASSERT_LT(scenario.robot.min_separation, 2.5);
  const Plan plan = plan_scenario(scenario);
  const std::vector<std::string> refusals = plan.refusals();
  ASSERT_FALSE(refusals.empty());
  const std::string& last = refusals.back();
  EXPECT_TRUE(contains(last, brute.a)) << last;
  EXPECT_TRUE(contains(last, brute.b)) << last;
  EXPECT_TRUE(contains(last, "t = " + format_value(brute.time_s) + " s")) << last;
  EXPECT_TRUE(contains(last, "robot.min_separation")) << last;
}

// ---------------------------------------------------------------------------------------------------
// The examples load and plan without refusals, as a user would run them (at their own sim.dt: the
// wheel accelerations are differences over dt). One test per file so that CTest can run them in parallel.

std::vector<std::string> example_files() {
  std::vector<std::string> names;
  if (std::filesystem::is_directory(kExamples)) {
    for (const auto& entry : std::filesystem::directory_iterator(kExamples)) {
      if (entry.path().extension() == ".yaml") names.push_back(entry.path().filename().string());
    }
  }
  std::sort(names.begin(), names.end());
  return names;
}

TEST(Examples, AllFiveAreFound) {
  const std::vector<std::string> names = example_files();
  EXPECT_GE(names.size(), 5U) << kExamples;
  for (const char* expected :
       {"fig6_hermite.yaml", "loop_grid.yaml", "route_wedge.yaml", "tree_column.yaml", "u_turn_quintic.yaml"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  }
}

class Example : public ::testing::TestWithParam<std::string> {};

TEST_P(Example, LoadsAndPlansWithoutRefusals) {
  const std::string name = GetParam();
  Scenario scenario;
  ASSERT_NO_THROW(scenario = io::load_scenario(kExamples / name)) << name;
  const Plan plan = plan_scenario(scenario);
  EXPECT_TRUE(plan.refusals().empty()) << name << ":\n" << all_refusals(plan);
  EXPECT_TRUE(every_robot_feasible(plan)) << name;
  EXPECT_GE(plan.closest.distance_m, scenario.robot.min_separation) << name;
  const WheelExtremes worst = wheel_extremes(plan);
  EXPECT_LE(worst.speed, scenario.robot.max_wheel_speed + kLimitTolerance) << name;
  EXPECT_LE(worst.accel, scenario.robot.max_wheel_accel + kLimitTolerance) << name;
  EXPECT_LE(leader_max_accel(plan), scenario.leader.max_accel + kAccelTolerance) << name;
  const ReferenceState end = leader_states(plan).back();
  EXPECT_NEAR(end.x, scenario.leader.goal.x, 1e-9) << name;
  EXPECT_NEAR(end.y, scenario.leader.goal.y, 1e-9) << name;
  EXPECT_LT(std::abs(wrap_angle(end.heading - scenario.leader.goal.heading)), 1e-9) << name;
  std::cout << name << ": " << plan.robots.size() << " robots, " << plan.leader.duration() << " s"
            << (plan.time_scaling.applied
                    ? " (scaled from " + format_value(plan.time_scaling.original_duration_s) + " s)"
                    : "")
            << ", max wheel " << worst.speed << " m/s, max wheel accel " << worst.accel << " m/s^2, closest "
            << plan.closest.distance_m << " m\n";
}

INSTANTIATE_TEST_SUITE_P(Files, Example, ::testing::ValuesIn(example_files()),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           std::string id = info.param.substr(0, info.param.find('.'));
                           std::replace(id.begin(), id.end(), '-', '_');
                           return id;
                         });

}  // namespace
}  // namespace formation
