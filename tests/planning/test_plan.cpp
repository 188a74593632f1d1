// The planner end to end: sample times, the leader's trajectory, the followers' references (paper
// eq 15–25, docs/design.md, defects 5–7), the feasibility report and the formation shapes. Every check is
// against an independent computation: the closed-form cubic and its arc length by Simpson's rule,
// the rigid-body geometry of the formation, finite differences of the sampled positions and headings,
// and brute-force scans of the sampled wheel speeds.

#include "formation/planning/plan.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/core/kinematics.hpp"
#include "formation/core/same_bits.hpp"
#include "formation/core/validation.hpp"
#include "formation/planning/follower.hpp"
#include "formation/planning/formation_shape.hpp"
#include "formation/planning/trajectory.hpp"
#include "support/random_trees.hpp"
#include "support/sampled_plan.hpp"

namespace formation {
namespace {

constexpr std::uint64_t kSeed = 9;
constexpr int kScenariosPerDirection = 3;
constexpr double kRandomDt = 0.1;              // s, sampling of the random scenarios (the largest sim.dt)
constexpr double kGeometryTolerance = 1e-9;    // m: offsets and sides, exact up to rounding at ~100 m
constexpr double kArcTolerance = 1e-7;         // m: S(t) against Simpson's arc length of the sample's x
constexpr double kDerivativeTolerance = 2e-5;  // m/s and rad/s: Richardson-extrapolated central differences
constexpr double kWheelTolerance = 1e-12;      // m/s: v ∓ ω·l/2 is exact arithmetic
constexpr double kPassTolerance = 1e-9;       // m, m/s: the plan's pass (PassSampler) against exact references

Eigen::Matrix2d rotation(double angle) {
  return (Eigen::Matrix2d() << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle)).finished();
}

Eigen::Vector2d position_of(const ReferenceState& s) { return {s.x, s.y}; }

// The default scenario's planning parameters, sampled every 0.1 s instead of 0.01 s to keep the suite
// fast under sanitizers (the path, the profile and the limits are those of PlanningParams{}); planned
// once for every test.
PlanningParams default_params() {
  PlanningParams params;
  params.dt = 0.1;
  return params;
}

const Plan& default_plan() {
  static const Plan plan = make_plan(default_params());
  return plan;
}

// No robot's reference breaks a limit (what Plan::feasible() was; the separation is not looked at).
bool every_robot_feasible(const Plan& plan) {
  return std::all_of(plan.robots.begin(), plan.robots.end(), [](const RobotPlan& r) { return r.feasible(); });
}

// T(S) of eq (9), for the profile's own peak speed (triangular profiles included), as a closed form.
double time_of_distance(double s, double length, double max_speed, double max_accel) {
  const double peak = std::min(max_speed, std::sqrt(length * max_accel));
  const double t1 = peak / max_accel;
  const double accel_distance = 0.5 * peak * t1;
  const double t_max = 2.0 * t1 + (length - 2.0 * accel_distance) / peak;
  if (s <= accel_distance) return std::sqrt(2.0 * s / max_accel);
  if (s <= length - accel_distance) return (s - accel_distance) / peak + t1;
  return t_max - std::sqrt(2.0 * (length - s) / max_accel);
}

// A scenario in the cubic's valid domain: goal 30–70 m away along x (toward +x for sigma = +1),
// headings within ±60° of the direction of travel, random formation side and limits. Short and fast,
// so that a plan has about a thousand samples.
PlanningParams random_params(std::mt19937_64& rng, double sigma) {
  std::uniform_real_distribution<double> coordinate(-50.0, 50.0);
  std::uniform_real_distribution<double> distance(30.0, 70.0);
  std::uniform_real_distribution<double> lateral(-0.5, 0.5);
  std::uniform_real_distribution<double> deviation(-deg_to_rad(60.0), deg_to_rad(60.0));
  std::uniform_real_distribution<double> side(2.0, 12.0);
  std::uniform_real_distribution<double> speed(1.5, 3.0);
  std::uniform_real_distribution<double> accel(0.3, 1.5);
  const double base = sigma > 0.0 ? 0.0 : std::numbers::pi;
  PlanningParams params;
  const double length = distance(rng);
  params.leader.start = {coordinate(rng), coordinate(rng), wrap_angle(base + deviation(rng))};
  params.leader.goal = {params.leader.start.x + sigma * length, params.leader.start.y + lateral(rng) * length,
                        wrap_angle(base + deviation(rng))};
  params.leader.max_speed = speed(rng);
  params.leader.max_accel = accel(rng);
  params.formation.side = side(rng);
  params.robot.max_wheel_speed = 100.0;  // the wheel limits are not what these scenarios test
  params.robot.max_wheel_accel = 100.0;
  params.dt = kRandomDt;
  return params;
}

// A plan of a random scenario in which no follower has to reverse: its velocities are smooth
// between the profile's phase changes, so finite differences apply.
Plan random_forward_plan(std::mt19937_64& rng, double sigma) {
  for (int attempt = 0; attempt < 100; ++attempt) {
    Plan plan = make_plan(random_params(rng, sigma));
    const std::vector<SampledRobot> samples = sample_plan(plan);
    const bool forward = std::all_of(samples.begin(), samples.end(), [](const SampledRobot& r) {
      return std::all_of(r.states.begin(), r.states.end(), [](const ReferenceState& s) { return s.v >= 0.0; });
    });
    if (forward) return plan;
  }
  ADD_FAILURE() << "no forward-only scenario in 100 draws";
  return make_plan(default_params());
}

// The closed-form cubic of a plan, y(x) and its derivatives.
struct Cubic {
  std::array<double, 4> a;
  double y(double x) const { return a[0] + x * (a[1] + x * (a[2] + x * a[3])); }
  double dy(double x) const { return a[1] + x * (2.0 * a[2] + 3.0 * a[3] * x); }
  double d2y(double x) const { return 2.0 * a[2] + 6.0 * a[3] * x; }
  // ∫ √(1 + y'²) dx from x0 to x1 (absolute), composite Simpson with n (even) intervals.
  double arc(double x0, double x1, int n = 2000) const {
    const double h = (x1 - x0) / n;
    const auto f = [&](double x) { return std::sqrt(1.0 + dy(x) * dy(x)); };
    double sum = f(x0) + f(x1);
    for (int i = 1; i < n; ++i) sum += (i % 2 == 1 ? 4.0 : 2.0) * f(x0 + i * h);
    return std::abs(sum * h / 3.0);
  }
};

Cubic cubic_of(const Plan& plan) {
  EXPECT_TRUE(plan.path().cubic_coefficients().has_value());
  return {*plan.path().cubic_coefficients()};
}

// True when t is within `margin` of a time at which the profile's acceleration jumps (or an end).
bool near_phase_change(const MotionProfile& profile, double t, double margin) {
  for (const double kink : {0.0, profile.accel_time(), profile.cruise_end(), profile.duration()}) {
    if (std::abs(t - kink) < margin) return true;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// Sample times

TEST(SampleTimes, StartAtZeroStepDtEndExactlyAtTheDuration) {
  const std::vector<std::pair<double, double>> cases{
      {1.0, 0.1}, {0.3, 0.1},  {0.95, 0.1},       {123.456, 0.01}, {10.0, 0.01},
      {2.0, 0.3}, {0.05, 0.1}, {1.0 + 1e-9, 0.1},  // a remainder far below dt: no extra sample of width 1e-9
      {7.0, 7.0}, {0.0, 0.1}};
  for (const auto& [duration, dt] : cases) {
    const std::vector<double> t = sample_times(duration, dt);
    ASSERT_FALSE(t.empty());
    EXPECT_EQ(t.front(), 0.0) << duration << "/" << dt;
    EXPECT_EQ(t.back(), duration) << duration << "/" << dt;
    // Samples land on k·dt; only the last step may differ from dt, and it is never (almost) zero.
    const auto expected_count = static_cast<std::size_t>(std::ceil(duration / dt - 1e-6)) + 1;
    EXPECT_EQ(t.size(), duration == 0.0 ? 1U : expected_count) << duration << "/" << dt;
    for (std::size_t k = 1; k < t.size(); ++k) {
      const double step = t[k] - t[k - 1];
      EXPECT_GT(step, 1e-6 * dt) << duration << "/" << dt << " k " << k;
      if (k + 1 < t.size()) {
        EXPECT_NEAR(t[k], static_cast<double>(k) * dt, 1e-12 * duration) << duration << "/" << dt << " k " << k;
      } else {
        EXPECT_LE(step, dt * (1.0 + 1e-6)) << duration << "/" << dt;
      }
    }
  }
}

TEST(SampleTimes, RefusesBadSteps) {
  EXPECT_THROW(static_cast<void>(sample_times(1.0, 0.0)), ParameterError);
  EXPECT_THROW(static_cast<void>(sample_times(1.0, -0.1)), ParameterError);
  EXPECT_THROW(static_cast<void>(sample_times(1.0, std::numeric_limits<double>::quiet_NaN())), ParameterError);
  EXPECT_THROW(static_cast<void>(sample_times(-1.0, 0.1)), ParameterError);
  try {
    static_cast<void>(sample_times(1.0, 0.0));
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), "sample_times dt");
  }
}

// ---------------------------------------------------------------------------------------------
// The leader's trajectory

class Direction : public ::testing::TestWithParam<double> {};

TEST_P(Direction, LeaderPositionsAreTheProfileDistanceAlongTheCubic) {
  std::mt19937_64 rng(kSeed);
  for (int trial = 0; trial < kScenariosPerDirection; ++trial) {
    const Plan plan = make_plan(random_params(rng, GetParam()));
    const Cubic cubic = cubic_of(plan);
    const Pose2 start = plan.params.leader.start;
    const double sigma = GetParam();
    ASSERT_EQ(plan.robots.front().name, "leader");
    const SampledRobot leader = sample_plan(plan).front();
    ASSERT_EQ(leader.states.size(), plan.times.size());
    // S_max of eq (4), by Simpson on y(x), and the duration of eq (7) from the closed-form profile.
    const double length = cubic.arc(start.x, plan.params.leader.goal.x, 20000);
    EXPECT_NEAR(plan.leader.arc().length(), length, 1e-9 * length);
    for (std::size_t k = 0; k < plan.times.size(); k += 37) {
      const ReferenceState& s = leader.states[k];
      EXPECT_EQ(s.t, plan.times[k]);
      // On the curve: y = y(x); and the arc length from the start to x is S(t).
      EXPECT_NEAR(s.y, cubic.y(s.x), 1e-9 * (1.0 + std::abs(s.y))) << "t " << s.t;
      EXPECT_NEAR(cubic.arc(start.x, s.x), plan.profile().at(s.t).s, kArcTolerance * (1.0 + length)) << "t " << s.t;
      // Heading: the exact tangent σ·(1, y') through atan2; v = V(t); ω = v·κ with κ of docs/design.md, defect 3.
      const double slope = cubic.dy(s.x);
      EXPECT_LT(std::abs(wrap_angle(s.heading - std::atan2(sigma * slope, sigma))), 1e-9) << "t " << s.t;
      const double kappa = sigma * cubic.d2y(s.x) / std::pow(1.0 + slope * slope, 1.5);
      EXPECT_NEAR(s.curvature, kappa, 1e-9 * (1.0 + std::abs(kappa)));
      EXPECT_NEAR(s.v, plan.profile().at(s.t).v, 1e-12);
      EXPECT_NEAR(s.omega, s.v * kappa, 1e-9);
    }
    EXPECT_NEAR(leader.states.front().x, start.x, 1e-12 * (1.0 + std::abs(start.x)));
    EXPECT_NEAR(leader.states.back().x, plan.params.leader.goal.x, 1e-9 * (1.0 + length));
    EXPECT_NEAR(leader.states.back().y, plan.params.leader.goal.y, 1e-9 * (1.0 + length));
    EXPECT_EQ(leader.states.front().v, 0.0);
    EXPECT_NEAR(leader.states.back().v, 0.0, 1e-12);
  }
}

TEST_P(Direction, LeaderMotionDerivativesMatchFiniteDifferences) {
  // motion_at's acceleration and α are what carry the followers' exact velocities (docs/design.md, defect 6).
  std::mt19937_64 rng(kSeed + 1);
  constexpr double kStep = 1e-3;
  for (int trial = 0; trial < kScenariosPerDirection; ++trial) {
    const Plan plan = make_plan(random_params(rng, GetParam()));
    const LeaderTrajectory& leader = plan.leader;
    for (int i = 1; i < 40; ++i) {
      const double t = leader.duration() * i / 40.0;
      if (near_phase_change(plan.profile(), t, 2.0 * kStep)) continue;
      const FrameMotion m = leader.motion_at(t);
      const FrameMotion before = leader.motion_at(t - kStep);
      const FrameMotion after = leader.motion_at(t + kStep);
      const Eigen::Vector2d velocity = (after.position - before.position) / (2.0 * kStep);
      const Eigen::Vector2d acceleration = (after.velocity - before.velocity) / (2.0 * kStep);
      EXPECT_LT((m.velocity - velocity).norm(), 1e-5) << "t " << t;
      EXPECT_LT((m.acceleration - acceleration).norm(), 1e-5) << "t " << t;
      EXPECT_NEAR(m.omega, wrap_angle(after.heading - before.heading) / (2.0 * kStep), 1e-6) << "t " << t;
      EXPECT_NEAR(m.alpha, (after.omega - before.omega) / (2.0 * kStep), 1e-6) << "t " << t;
      const ReferenceState s = leader.state_at(t);
      EXPECT_EQ(s.x, m.position.x());
      EXPECT_EQ(s.heading, m.heading);
      EXPECT_EQ(s.omega, m.omega);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// The followers

TEST_P(Direction, FollowersHoldTheTriangleBehindTheLeader) {
  std::mt19937_64 rng(kSeed + 2);
  const double root3_2 = std::sqrt(3.0) / 2.0;
  for (int trial = 0; trial < kScenariosPerDirection; ++trial) {
    const Plan plan = make_plan(random_params(rng, GetParam()));
    const double d = plan.params.formation.side;
    ASSERT_EQ(plan.robots.size(), 3U);
    const std::vector<SampledRobot> samples = sample_plan(plan);
    const std::size_t leader_index = plan.index_of("leader").value();
    const std::size_t left_index = plan.index_of("left").value();
    const std::size_t right_index = plan.index_of("right").value();
    const RobotPlan& left = plan.robots[left_index];
    const RobotPlan& right = plan.robots[right_index];
    EXPECT_EQ(left.parent, "leader");
    EXPECT_TRUE(plan.robots[leader_index].parent.empty());
    const std::vector<ReferenceState>& leader_states = samples[leader_index].states;
    const std::vector<ReferenceState>& left_states = samples[left_index].states;
    const std::vector<ReferenceState>& right_states = samples[right_index].states;
    // docs/design.md, defect 5: (−d√3/2, ±d/2) in the REP 103 leader frame.
    const Eigen::Vector2d left_offset(-d * root3_2, d / 2.0);
    const Eigen::Vector2d right_offset(-d * root3_2, -d / 2.0);
    EXPECT_LT((left.offset - left_offset).norm(), kGeometryTolerance);
    EXPECT_LT((right.offset - right_offset).norm(), kGeometryTolerance);
    for (std::size_t k = 0; k < plan.times.size(); ++k) {
      const Eigen::Vector2d p_leader = position_of(leader_states[k]);
      const Eigen::Vector2d p_left = position_of(left_states[k]);
      const Eigen::Vector2d p_right = position_of(right_states[k]);
      const Eigen::Matrix2d r_t = rotation(leader_states[k].heading).transpose();
      const Eigen::Vector2d in_frame_left = r_t * (p_left - p_leader);
      const Eigen::Vector2d in_frame_right = r_t * (p_right - p_leader);
      ASSERT_LT((in_frame_left - left_offset).norm(), kGeometryTolerance) << "t " << plan.times[k];
      ASSERT_LT((in_frame_right - right_offset).norm(), kGeometryTolerance) << "t " << plan.times[k];
      // Behind the leader, the left one on its left.
      ASSERT_LT(in_frame_left.x(), 0.0);
      ASSERT_LT(in_frame_right.x(), 0.0);
      ASSERT_GT(in_frame_left.y(), 0.0);
      ASSERT_LT(in_frame_right.y(), 0.0);
      // An equilateral triangle of side d at every sample.
      ASSERT_NEAR((p_left - p_leader).norm(), d, kGeometryTolerance);
      ASSERT_NEAR((p_right - p_leader).norm(), d, kGeometryTolerance);
      ASSERT_NEAR((p_left - p_right).norm(), d, kGeometryTolerance);
      ASSERT_EQ(left_states[k].t, plan.times[k]);
    }
  }
}

TEST_P(Direction, ExactVelocitiesAreTheDerivativesOfTheSampledReferences) {
  // Central differences over ±dt and ±2·dt, Richardson-combined (error O(dt⁴)), away from the times
  // at which the leader's acceleration jumps (there the references are only once differentiable).
  std::mt19937_64 rng(kSeed + 3);
  for (int trial = 0; trial < kScenariosPerDirection; ++trial) {
    const Plan plan = random_forward_plan(rng, GetParam());
    const double dt = plan.params.dt;
    const std::size_t n = plan.times.size();
    const std::vector<SampledRobot> samples = sample_plan(plan);
    for (std::size_t r = 0; r < plan.robots.size(); ++r) {
      const RobotPlan& robot = plan.robots[r];
      int checked = 0;
      for (std::size_t k = 2; k + 3 < n; ++k) {
        const double t = plan.times[k];
        if (near_phase_change(plan.profile(), t, 3.0 * dt)) continue;
        const auto& s = samples[r].states;
        const Eigen::Vector2d d1 = (position_of(s[k + 1]) - position_of(s[k - 1])) / (2.0 * dt);
        const Eigen::Vector2d d2 = (position_of(s[k + 2]) - position_of(s[k - 2])) / (4.0 * dt);
        const Eigen::Vector2d velocity = (4.0 * d1 - d2) / 3.0;
        const Eigen::Vector2d exact(s[k].v * std::cos(s[k].heading), s[k].v * std::sin(s[k].heading));
        ASSERT_LT((exact - velocity).norm(), kDerivativeTolerance * (1.0 + velocity.norm()))
            << robot.name << " t " << t;
        const double w1 = wrap_angle(s[k + 1].heading - s[k - 1].heading) / (2.0 * dt);
        const double w2 = wrap_angle(s[k + 2].heading - s[k - 2].heading) / (4.0 * dt);
        ASSERT_NEAR(s[k].omega, (4.0 * w1 - w2) / 3.0, kDerivativeTolerance) << robot.name << " t " << t;
        const double a1 = (s[k + 1].v - s[k - 1].v) / (2.0 * dt);
        const double a2 = (s[k + 2].v - s[k - 2].v) / (4.0 * dt);
        ASSERT_NEAR(s[k].accel, (4.0 * a1 - a2) / 3.0, kDerivativeTolerance) << robot.name << " t " << t;
        if (std::abs(s[k].v) > 1e-3) {
          EXPECT_NEAR(s[k].curvature, s[k].omega / s[k].v, 1e-9 * (1.0 + std::abs(s[k].curvature)));
        }
        ++checked;
      }
      EXPECT_GT(checked, static_cast<int>(n) / 2) << robot.name;
    }
  }
}

TEST_P(Direction, PaperVelocitiesConvergeToTheExactOnes) {
  // Eq (22)–(25) differentiate sampled positions: their error shrinks with dt. The paper's ω uses the
  // unsigned radius, so it is compared with |ω|, and its V with |v|.
  std::mt19937_64 rng(kSeed + 4);
  constexpr double kCoarseDt = 0.1;
  constexpr int kRefinement = 4;
  {
    const Plan coarse = random_forward_plan(rng, GetParam());
    ASSERT_EQ(coarse.params.dt, kCoarseDt);
    PlanningParams params = coarse.params;
    params.dt = kCoarseDt / kRefinement;
    const Plan fine = make_plan(params);
    const std::vector<SampledRobot> coarse_samples = sample_plan(coarse);
    const std::vector<SampledRobot> fine_samples = sample_plan(fine);
    for (std::size_t r = 0; r < coarse.robots.size(); ++r) {
      const auto errors = [&](const Plan& plan, const std::vector<SampledRobot>& samples, int stride) {
        double v_error = 0.0;
        double omega_error = 0.0;
        // The common times k·coarse_dt, leaving out the last sample (the paper reuses a radius there).
        for (std::size_t k = 1; k + 1 < coarse.times.size(); ++k) {
          const std::size_t i = k * static_cast<std::size_t>(stride);
          EXPECT_NEAR(plan.times[i], coarse.times[k], 1e-9);
          const ReferenceState& exact = samples[r].states[i];
          const PaperVelocity& paper = samples[r].paper[i];
          v_error = std::max(v_error, std::abs(paper.v - std::abs(exact.v)));
          omega_error = std::max(omega_error, std::abs(paper.omega - std::abs(exact.omega)));
        }
        return std::pair{v_error, omega_error};
      };
      const auto [coarse_v, coarse_omega] = errors(coarse, coarse_samples, 1);
      const auto [fine_v, fine_omega] = errors(fine, fine_samples, kRefinement);
      const std::string& name = coarse.robots[r].name;
      if (name == "leader") {
        // The leader's paper velocities come from the path's own curvature: only ω's sign is lost.
        EXPECT_LT(coarse_v, 1e-12);
        EXPECT_LT(coarse_omega, 1e-12);
        continue;
      }
      EXPECT_GT(coarse_v, 1e-6) << name;  // eq (22) really is a numerical derivative
      EXPECT_LT(fine_v, 0.5 * coarse_v) << name;
      EXPECT_LT(fine_omega, 0.5 * coarse_omega) << name;
      EXPECT_LT(fine_v, 0.05) << name;
      EXPECT_LT(fine_omega, 0.01) << name;
    }
  }
}

TEST(BodyVelocityVariance, MatchesTheSpreadOfNoisyWheelReadings) {
  // 200 000 seeded readings of two wheels with independent Gaussian noise, through body_velocity.
  std::mt19937_64 rng(kSeed + 10);
  for (const auto& [sigma, wheel_base] : {std::pair{0.01, 0.5}, std::pair{0.05, 0.3}, std::pair{0.2, 1.2}}) {
    std::normal_distribution<double> noise(0.0, sigma);
    constexpr int kSamples = 200000;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    Eigen::Matrix2d sum_squares = Eigen::Matrix2d::Zero();
    for (int i = 0; i < kSamples; ++i) {
      const Eigen::Vector2d error =
          body_velocity({1.0 + noise(rng), 1.2 + noise(rng)}, wheel_base) - Eigen::Vector2d(1.1, 0.2 / wheel_base);
      sum += error;
      sum_squares += error * error.transpose();
    }
    const Eigen::Vector2d mean = sum / kSamples;
    const Eigen::Matrix2d covariance = sum_squares / kSamples - mean * mean.transpose();
    const double var_v = covariance(0, 0);
    const double var_w = covariance(1, 1);
    const Eigen::Vector2d predicted = body_velocity_variance(sigma, wheel_base);
    // A sample variance of 200 000 Gaussian draws is within 1.5 % of the truth at 5 standard errors.
    EXPECT_NEAR(var_v, predicted.x(), 0.016 * predicted.x()) << sigma << " " << wheel_base;
    EXPECT_NEAR(var_w, predicted.y(), 0.016 * predicted.y()) << sigma << " " << wheel_base;
    EXPECT_NEAR(covariance(0, 1), 0.0, 0.016 * std::sqrt(predicted.x() * predicted.y()));
  }
}

TEST(PaperFollowerVelocities, OnACircleAreTheChordSpeedAndTheCircleThroughThreePoints) {
  // Points on a circle of radius R at constant angular step: eq (22) gives the chord over the time,
  // 2R·sin(Δφ/2)/Δt, and the circle through three of them is the circle itself, so ω = V/R exactly.
  std::mt19937_64 rng(kSeed + 9);
  std::uniform_real_distribution<double> radius(0.5, 200.0);
  std::uniform_real_distribution<double> step(0.001, 0.3);
  for (int trial = 0; trial < 20; ++trial) {
    const double r = radius(rng);
    const double dphi = step(rng);
    const double dt = 0.05;
    std::vector<Eigen::Vector2d> positions;
    std::vector<double> times;
    for (int k = 0; k < 30; ++k) {
      positions.emplace_back(3.0 + r * std::cos(k * dphi), -2.0 + r * std::sin(k * dphi));
      times.push_back(k * dt);
    }
    const double wheel_base = 0.5;
    const auto paper = paper_follower_velocities(positions, times, wheel_base);
    ASSERT_EQ(paper.size(), positions.size());
    EXPECT_EQ(paper.front().v, 0.0);
    const double chord_speed = 2.0 * r * std::sin(0.5 * dphi) / dt;
    for (std::size_t k = 1; k < paper.size(); ++k) {
      EXPECT_NEAR(paper[k].v, chord_speed, 1e-9 * chord_speed) << "trial " << trial << " k " << k;
      EXPECT_NEAR(paper[k].omega, chord_speed / r, 1e-6 * chord_speed / r) << "trial " << trial << " k " << k;
    }
  }
}

TEST(PaperFollowerVelocities, RefusesMismatchedOrNonIncreasingTimes) {
  const std::vector<Eigen::Vector2d> positions{{0.0, 0.0}, {1.0, 0.0}, {2.0, 0.5}};
  const auto expect_refused = [&](const std::vector<double>& times, const std::string& part) {
    try {
      static_cast<void>(paper_follower_velocities(positions, times, 0.5));
      ADD_FAILURE() << "accepted times for " << part;
    } catch (const std::invalid_argument& error) {
      EXPECT_NE(std::string(error.what()).find(part), std::string::npos) << error.what();
    }
  };
  expect_refused({0.0, 0.1}, "3 positions but 2 times");
  expect_refused({0.0, 0.1, 0.1}, "times[2] = 0.1 follows 0.1");
  expect_refused({0.0, -0.1, 0.2}, "times[1] = -0.1 follows 0");
}

TEST_P(Direction, WheelSpeedsFollowTheSignedConvention) {
  std::mt19937_64 rng(kSeed + 5);
  int left_turns = 0;
  int right_turns = 0;
  for (int trial = 0; trial < 2; ++trial) {
    const Plan plan = make_plan(random_params(rng, GetParam()));
    const double l = plan.params.robot.wheel_base;
    const std::vector<SampledRobot> samples = sample_plan(plan);
    for (std::size_t r = 0; r < plan.robots.size(); ++r) {
      const RobotPlan& robot = plan.robots[r];
      const SampledRobot& sampled = samples[r];
      ASSERT_EQ(sampled.paper.size(), sampled.states.size());
      for (std::size_t k = 0; k < sampled.states.size(); ++k) {
        const ReferenceState& s = sampled.states[k];
        ASSERT_NEAR(s.v_left, s.v - s.omega * l / 2.0, kWheelTolerance);
        ASSERT_NEAR(s.v_right, s.v + s.omega * l / 2.0, kWheelTolerance);
        const PaperVelocity& p = sampled.paper[k];
        // Eq (13)–(14), ω(R ∓ l/2), is V ∓ ω·l/2 with the paper's unsigned ω.
        ASSERT_GE(p.omega, 0.0);
        ASSERT_NEAR(p.v_left, p.v - p.omega * l / 2.0, kWheelTolerance);
        ASSERT_NEAR(p.v_right, p.v + p.omega * l / 2.0, kWheelTolerance);
        if (robot.name != "leader" || s.v <= 0.0) continue;
        // docs/design.md, defect 3: the paper's formula is right on left turns and swaps the wheels on right turns.
        if (s.curvature > 1e-9) {
          ++left_turns;
          ASSERT_NEAR(p.v_left, s.v_left, kWheelTolerance) << "t " << s.t;
          ASSERT_NEAR(p.v_right, s.v_right, kWheelTolerance) << "t " << s.t;
        } else if (s.curvature < -1e-9) {
          ++right_turns;
          ASSERT_NEAR(p.v_left, s.v_right, kWheelTolerance) << "t " << s.t;
          ASSERT_NEAR(p.v_right, s.v_left, kWheelTolerance) << "t " << s.t;
          ASSERT_GT(s.v_left, s.v_right);  // the outer (left) wheel is the faster one on a right turn
        }
      }
    }
  }
  // The draws turn both ways, so that both halves of the paper's defect are exercised.
  EXPECT_GT(left_turns, 0);
  EXPECT_GT(right_turns, 0);
}

INSTANTIATE_TEST_SUITE_P(TowardPlusAndMinusX, Direction, ::testing::Values(1.0, -1.0),
                         [](const ::testing::TestParamInfo<double>& info) {
                           return info.param > 0.0 ? std::string("plus_x") : std::string("minus_x");
                         });

// ---------------------------------------------------------------------------------------------
// The paper's scenario and its figures

TEST(DefaultScenario, TurnsRightThenLeft) {
  // The paper's Fig. 9: the robots first turn right, then left.
  const Plan& plan = default_plan();
  const SampledRobot leader = sample_plan(plan).front();
  std::vector<int> signs;
  for (const ReferenceState& s : leader.states) {
    const int sign = s.curvature > 1e-9 ? 1 : (s.curvature < -1e-9 ? -1 : 0);
    if (sign != 0 && (signs.empty() || signs.back() != sign)) signs.push_back(sign);
  }
  EXPECT_EQ(signs, (std::vector<int>{-1, 1}));
  // The path of PlanningParams{} itself (the sampling step does not enter the geometry): the same signs.
  const PlanningParams exact;
  const Path path = make_cubic_path(exact.leader.start, exact.leader.goal);
  std::vector<int> path_signs;
  for (int i = 0; i <= 1000; ++i) {
    const double kappa = path.evaluate(i / 1000.0).curvature();
    const int sign = kappa > 1e-9 ? 1 : (kappa < -1e-9 ? -1 : 0);
    if (sign != 0 && (path_signs.empty() || path_signs.back() != sign)) path_signs.push_back(sign);
  }
  EXPECT_EQ(path_signs, (std::vector<int>{-1, 1}));
  // The same from the closed form: y'' = 2a₂ + 6a₃x changes sign once in (x1, x2), from − to +.
  const Cubic cubic = cubic_of(plan);
  EXPECT_LT(cubic.d2y(plan.params.leader.start.x), 0.0);
  EXPECT_GT(cubic.d2y(plan.params.leader.goal.x), 0.0);
  EXPECT_TRUE(every_robot_feasible(plan));
  EXPECT_EQ(plan.robots.size(), 3U);
}

TEST(DefaultScenario, IsFeasibleByABruteForceScan) {
  const Plan& plan = default_plan();
  EXPECT_TRUE(every_robot_feasible(plan));
  const std::vector<SampledRobot> samples = sample_plan(plan);
  for (std::size_t r = 0; r < plan.robots.size(); ++r) {
    const RobotPlan& robot = plan.robots[r];
    EXPECT_TRUE(robot.feasible()) << robot.name;
    double max_wheel = 0.0;
    double max_speed = 0.0;
    for (const ReferenceState& s : samples[r].states) {
      EXPECT_GE(s.v, 0.0) << robot.name << " t " << s.t;
      max_wheel = std::max({max_wheel, std::abs(s.v_left), std::abs(s.v_right)});
      max_speed = std::max(max_speed, std::abs(s.v));
    }
    EXPECT_LE(max_wheel, plan.params.robot.max_wheel_speed) << robot.name;
    EXPECT_NEAR(robot.max_wheel_speed, max_wheel, kPassTolerance) << robot.name;
    EXPECT_NEAR(robot.max_speed, max_speed, kPassTolerance) << robot.name;
  }
  // The outer follower drives faster than the leader somewhere in the turns (docs/design.md, defect 7).
  EXPECT_GT(std::max(plan.robots[1].max_speed, plan.robots[2].max_speed), plan.robots[0].max_speed);
}

TEST(Scenario2ndAnd3rdQuadrants, TravelTowardMinusXIsNotFolded) {
  PlanningParams params = default_params();
  params.leader.start = {0.0, 0.0, deg_to_rad(150.0)};
  params.leader.goal = {-100.0, -30.0, deg_to_rad(200.0)};
  const Plan plan = make_plan(params);
  const std::vector<SampledRobot> samples = sample_plan(plan);
  const SampledRobot& leader = samples.front();
  EXPECT_NEAR(leader.states.front().heading, deg_to_rad(150.0), 1e-9);
  EXPECT_NEAR(leader.states.back().heading, deg_to_rad(-160.0), 1e-9);
  EXPECT_NEAR(leader.states.back().x, -100.0, 1e-9);
  EXPECT_NEAR(leader.states.back().y, -30.0, 1e-9);
  for (const ReferenceState& s : leader.states) {
    ASSERT_GT(std::abs(s.heading), std::numbers::pi / 2.0) << "t " << s.t;  // 2nd or 3rd quadrant
  }
  // The followers are still behind the leader, the left one on the leader's left.
  for (std::size_t k = 0; k < plan.times.size(); k += 50) {
    const Eigen::Matrix2d r_t = rotation(leader.states[k].heading).transpose();
    const ReferenceState& left_state = samples[plan.index_of("left").value()].states[k];
    const Eigen::Vector2d left = r_t * (position_of(left_state) - position_of(leader.states[k]));
    EXPECT_LT(left.x(), 0.0);
    EXPECT_GT(left.y(), 0.0);
  }
}

TEST(Scenario2ndAnd3rdQuadrants, Fig6HeadingsAreRefused) {
  // θ1 = 130°, θ2 = 80°, goal toward +x: the paper's Fig. 6 silently folds this; the planner refuses.
  PlanningParams params;
  params.leader.start.heading = deg_to_rad(130.0);
  params.leader.goal.heading = deg_to_rad(80.0);
  try {
    static_cast<void>(make_plan(params));
    FAIL() << "the Fig. 6 headings were accepted";
  } catch (const ParameterError& error) {
    const std::string what = error.what();
    EXPECT_EQ(error.field(), "leader.start.heading_deg");
    EXPECT_EQ(what.rfind("leader.start.heading_deg: ", 0), 0U) << what;
    EXPECT_NE(what.find("130"), std::string::npos) << what;
    EXPECT_NE(what.find("outside the cubic path's domain"), std::string::npos) << what;
    EXPECT_NE(what.find("toward +x"), std::string::npos) << what;
  }
}

// ---------------------------------------------------------------------------------------------
// Feasibility (docs/design.md, defect 7)

TEST(Feasibility, FollowerBeyondTheTurningCentreMustReverse) {
  // The default path turns right first. A follower on the leader's right whose lateral offset exceeds
  // the turn's radius lies beyond the instantaneous centre of rotation: its velocity in the leader
  // frame is v·(1 − κ·o_y, κ·o_x), backwards wherever κ·o_y > 1.
  PlanningParams params = default_params();
  const Cubic cubic = cubic_of(default_plan());
  const double x1 = params.leader.start.x;
  const double x2 = params.leader.goal.x;
  const auto kappa = [&](double x) { return cubic.d2y(x) / std::pow(1.0 + cubic.dy(x) * cubic.dy(x), 1.5); };
  constexpr int kScan = 20000;
  double min_kappa = 0.0;
  for (int i = 0; i <= kScan; ++i) min_kappa = std::min(min_kappa, kappa(x1 + (x2 - x1) * i / kScan));
  ASSERT_LT(min_kappa, 0.0);
  // Just past the tightest radius: κ·o_y > 1 only around the tightest point of the right turn, so
  // the violation starts part way along the path.
  const double lateral = -1.0 / (0.9 * std::abs(min_kappa));
  ASSERT_LT(kappa(x1) * lateral, 1.0);
  params.formation.shape = FormationShape::custom;
  params.formation.followers = {{"wide", {-1.0, lateral}, "leader"}, {"near", {-2.0, 1.0}, "leader"}};
  const Plan plan = make_plan(params);
  EXPECT_FALSE(every_robot_feasible(plan));
  const RobotPlan& wide = plan.robots[plan.index_of("wide").value()];
  const RobotPlan& near = plan.robots[plan.index_of("near").value()];
  const auto reverse_of = [](const RobotPlan& robot) {
    return std::find_if(robot.violations.begin(), robot.violations.end(),
                        [](const Violation& v) { return v.kind == ViolationKind::reverse; });
  };
  EXPECT_EQ(reverse_of(near), near.violations.end());
  const auto reverse = reverse_of(wide);
  ASSERT_NE(reverse, wide.violations.end());
  EXPECT_LT(reverse->first_value, 0.0);
  EXPECT_EQ(reverse->limit, 0.0);
  EXPECT_LE(reverse->worst_value, reverse->first_value);
  EXPECT_GE(reverse->worst_time_s, reverse->first_time_s);

  // When it starts: the first x with κ(x)·o_y > 1 (scan, then bisection), its arc length by Simpson,
  // and T(s) of eq (9). The first sample at or after that time reports it.
  double lo = x1;
  for (int i = 0; i <= kScan; ++i) {
    const double x = x1 + (x2 - x1) * i / kScan;
    if (kappa(x) * lateral > 1.0) break;
    lo = x;
  }
  double hi = lo + (x2 - x1) / kScan;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (kappa(mid) * lateral > 1.0 ? hi : lo) = mid;
  }
  const double t_star =
      time_of_distance(cubic.arc(x1, hi), cubic.arc(x1, x2, 20000), params.leader.max_speed, params.leader.max_accel);
  EXPECT_GT(t_star, params.dt);
  EXPECT_GE(reverse->first_time_s, t_star - 1e-6);
  EXPECT_LE(reverse->first_time_s, t_star + params.dt + 1e-6);

  const std::string message = reverse->describe("wide");
  EXPECT_EQ(message.rfind("wide: ", 0), 0U) << message;
  EXPECT_NE(message.find("reverse"), std::string::npos) << message;
  EXPECT_NE(message.find(format_value(reverse->first_time_s)), std::string::npos) << message;
  EXPECT_NE(message.find(format_value(reverse->first_value)), std::string::npos) << message;
  // The plan's refusals carry it too.
  const std::vector<std::string> refusals = plan.refusals();
  EXPECT_NE(std::find(refusals.begin(), refusals.end(), message), refusals.end());
}

TEST(Feasibility, LowWheelLimitIsReportedAsABruteForceScanFindsIt) {
  PlanningParams params = default_params();
  params.robot.max_wheel_speed = 0.8;  // below V_max = 1 m/s
  const Plan plan = make_plan(params);
  EXPECT_FALSE(every_robot_feasible(plan));
  const std::vector<SampledRobot> samples = sample_plan(plan);
  for (std::size_t r = 0; r < plan.robots.size(); ++r) {
    const RobotPlan& robot = plan.robots[r];
    const WheelSpeedScan scan = scan_wheel_speeds(samples[r].states, params.robot.max_wheel_speed);
    ASSERT_GE(scan.first_time, 0.0) << robot.name;  // every robot exceeds 0.8 m/s at cruise
    const auto found = std::find_if(robot.violations.begin(), robot.violations.end(),
                                    [](const Violation& v) { return v.kind == ViolationKind::wheel_speed; });
    ASSERT_NE(found, robot.violations.end()) << robot.name;
    EXPECT_GE(found->first_time_s, 0.0);
    EXPECT_EQ(found->first_time_s, scan.first_time) << robot.name;
    EXPECT_NEAR(found->first_value, scan.first_value, kPassTolerance) << robot.name;
    EXPECT_GT(found->first_value, found->limit);
    EXPECT_EQ(found->limit, 0.8);
    EXPECT_NEAR(found->worst_value, scan.worst, kPassTolerance) << robot.name;
    const std::string message = found->describe(robot.name);
    EXPECT_NE(message.find(robot.name), std::string::npos) << message;
    EXPECT_NE(message.find("robot.max_wheel_speed"), std::string::npos) << message;
    EXPECT_NE(message.find("0.8"), std::string::npos) << message;
  }
}

TEST(Feasibility, FindViolationsOnHandMadeStates) {
  RobotParams robot;
  robot.max_wheel_speed = 1.0;
  robot.max_wheel_accel = 1.0;
  std::vector<ReferenceState> states(5);
  for (std::size_t k = 0; k < states.size(); ++k) states[k].t = static_cast<double>(k);
  states[1].v_right = 1.5;
  states[2].v_left = -2.0;  // |wheel| counts: a wheel spinning backwards fast also breaks the limit
  states[3].v = -0.1;
  states[4].v = -0.3;
  // Wheel accelerations by hand, one second apart: 1.5 (right, t = 1), 2 (left, t = 2), 2 (left, t = 3).
  const std::vector<WheelSpeeds> accelerations = wheel_accelerations(states);
  ASSERT_EQ(accelerations.size(), states.size());
  EXPECT_EQ(accelerations[0].left, 0.0);
  EXPECT_EQ(accelerations[1].right, 1.5);
  EXPECT_EQ(accelerations[2].left, -2.0);
  EXPECT_EQ(accelerations[2].right, -1.5);
  EXPECT_EQ(accelerations[3].left, 2.0);
  const std::vector<Violation> found = find_violations(states, robot);
  ASSERT_EQ(found.size(), 3U);
  std::set<ViolationKind> kinds;
  for (const Violation& v : found) {
    kinds.insert(v.kind);
    switch (v.kind) {
      case ViolationKind::wheel_speed:
        EXPECT_EQ(v.first_time_s, 1.0);
        EXPECT_EQ(v.first_value, 1.5);
        EXPECT_EQ(v.worst_time_s, 2.0);
        EXPECT_EQ(v.worst_value, 2.0);
        EXPECT_EQ(v.limit, 1.0);
        break;
      case ViolationKind::wheel_accel:
        EXPECT_EQ(v.first_time_s, 1.0);
        EXPECT_EQ(v.first_value, 1.5);
        EXPECT_EQ(v.worst_time_s, 2.0);  // the first of the two equal worst ones
        EXPECT_EQ(v.worst_value, 2.0);
        EXPECT_EQ(v.limit, 1.0);
        break;
      case ViolationKind::reverse:
        EXPECT_EQ(v.first_time_s, 3.0);
        EXPECT_EQ(v.first_value, -0.1);
        EXPECT_EQ(v.worst_time_s, 4.0);
        EXPECT_EQ(v.worst_value, -0.3);
        EXPECT_EQ(v.limit, 0.0);
        break;
    }
  }
  EXPECT_EQ(kinds.size(), 3U);
  EXPECT_TRUE(find_violations(std::vector<ReferenceState>(3), robot).empty());
  EXPECT_EQ(to_string(ViolationKind::wheel_speed), "wheel_speed");
  EXPECT_EQ(to_string(ViolationKind::reverse), "reverse");
  EXPECT_EQ(to_string(ViolationKind::wheel_accel), "wheel_accel");
}

// ---------------------------------------------------------------------------------------------
// Formation shapes and follower trees

TEST(FormationShapes, TriangleOffsetsAreEq18And20InTheRep103Frame) {
  FormationParams params;
  params.side = 7.0;
  const std::vector<FollowerSpec> followers = formation_followers(params);
  ASSERT_EQ(followers.size(), 2U);
  EXPECT_EQ(followers[0].name, "left");
  EXPECT_EQ(followers[1].name, "right");
  EXPECT_NEAR(followers[0].offset.x(), -7.0 * std::sqrt(3.0) / 2.0, 1e-15);
  EXPECT_NEAR(followers[0].offset.y(), 3.5, 1e-15);
  EXPECT_NEAR(followers[1].offset.x(), -7.0 * std::sqrt(3.0) / 2.0, 1e-15);
  EXPECT_NEAR(followers[1].offset.y(), -3.5, 1e-15);
  // The three robots form an equilateral triangle of side d.
  EXPECT_NEAR(followers[0].offset.norm(), 7.0, 1e-12);
  EXPECT_NEAR((followers[0].offset - followers[1].offset).norm(), 7.0, 1e-12);
}

void expect_distinct(const std::vector<FollowerSpec>& followers, const std::string& label) {
  std::set<std::string> names;
  for (std::size_t i = 0; i < followers.size(); ++i) {
    EXPECT_TRUE(names.insert(followers[i].name).second) << label << ": duplicate name " << followers[i].name;
    EXPECT_NE(followers[i].name, "leader") << label;
    EXPECT_GT(followers[i].offset.norm(), 1e-9) << label << ": " << followers[i].name << " on the leader";
    EXPECT_LE(followers[i].offset.x(), 0.0) << label << ": " << followers[i].name << " ahead of the leader";
    for (std::size_t j = 0; j < i; ++j) {
      EXPECT_GT((followers[i].offset - followers[j].offset).norm(), 1e-9)
          << label << ": " << followers[i].name << " and " << followers[j].name << " share an offset";
    }
  }
}

TEST(FormationShapes, EveryShapeGivesTheRequestedCountAtDistinctSlots) {
  for (const FormationShape shape :
       {FormationShape::line, FormationShape::column, FormationShape::wedge, FormationShape::grid}) {
    for (const int count : {1, 2, 3, 4, 5, 8, 13}) {
      for (const int columns : {1, 2, 3, 4}) {
        if (shape != FormationShape::grid && columns != 1) continue;
        FormationParams params;
        params.shape = shape;
        params.count = count;
        params.columns = columns;
        params.spacing = 2.5;
        const std::vector<FollowerSpec> followers = formation_followers(params);
        const std::string label =
            to_string(shape) + " count " + std::to_string(count) + " columns " + std::to_string(columns);
        ASSERT_EQ(followers.size(), static_cast<std::size_t>(count)) << label;
        expect_distinct(followers, label);
        for (const FollowerSpec& f : followers) {
          EXPECT_EQ(f.parent, "leader") << label;
          switch (shape) {
            case FormationShape::line: EXPECT_EQ(f.offset.x(), 0.0) << label; break;    // abreast
            case FormationShape::column: EXPECT_EQ(f.offset.y(), 0.0) << label; break;  // single file
            case FormationShape::wedge:  // arms at 30° from the leader's axis, backwards
              EXPECT_NEAR(std::atan2(std::abs(f.offset.y()), -f.offset.x()), deg_to_rad(30.0), 1e-12) << label;
              break;
            case FormationShape::grid: {  // on the lattice `spacing` apart, at most `columns` per row
              const double row = -f.offset.x() / params.spacing;
              const double lateral = f.offset.y() / params.spacing;
              EXPECT_NEAR(row, std::round(row), 1e-12) << label;
              EXPECT_NEAR(lateral, std::round(lateral), 1e-12) << label;
              break;
            }
            default: break;
          }
        }
        if (shape == FormationShape::grid) {
          std::map<long, int> per_row;
          for (const FollowerSpec& f : followers) ++per_row[std::lround(-f.offset.x() / params.spacing)];
          ++per_row[0];  // the leader's row
          for (const auto& [row, robots] : per_row) EXPECT_LE(robots, columns) << label << " row " << row;
        }
        // Neighbours are `spacing` apart: the nearest other robot (leader included) of every follower.
        for (const FollowerSpec& f : followers) {
          double nearest = f.offset.norm();
          for (const FollowerSpec& g : followers) {
            if (&g != &f) nearest = std::min(nearest, (f.offset - g.offset).norm());
          }
          EXPECT_NEAR(nearest, params.spacing, 1e-12) << label << " " << f.name;
        }
      }
    }
  }
  FormationParams diamond;
  diamond.shape = FormationShape::diamond;
  diamond.side = 4.0;
  const std::vector<FollowerSpec> followers = formation_followers(diamond);
  ASSERT_EQ(followers.size(), 3U);
  expect_distinct(followers, "diamond");
  // A rhombus of side d: every follower's two neighbours are d away.
  EXPECT_NEAR(followers[0].offset.norm(), 4.0, 1e-12);
  EXPECT_NEAR((followers[2].offset - followers[0].offset).norm(), 4.0, 1e-12);
  EXPECT_NEAR((followers[2].offset - followers[1].offset).norm(), 4.0, 1e-12);
}

std::string refusal(const FormationParams& params) {
  try {
    static_cast<void>(formation_followers(params));
  } catch (const ParameterError& error) {
    return error.what();
  }
  return "accepted";
}

TEST(FormationShapes, RefusesBadParameters) {
  FormationParams params;
  params.side = 0.0;
  EXPECT_NE(refusal(params).find("formation.side"), std::string::npos);
  params = {};
  params.shape = FormationShape::line;
  params.count = 0;
  EXPECT_NE(refusal(params).find("formation.count"), std::string::npos);
  params.count = 3;
  params.spacing = -1.0;
  EXPECT_NE(refusal(params).find("formation.spacing"), std::string::npos);
  params = {};
  params.shape = FormationShape::grid;
  params.columns = 0;
  EXPECT_NE(refusal(params).find("formation.columns"), std::string::npos);
  params = {};
  params.shape = FormationShape::custom;
  EXPECT_NE(refusal(params).find("formation.followers"), std::string::npos);
  params.followers = {{"a", {0.0, 0.0}, "leader"}};
  EXPECT_NE(refusal(params).find("on top of its leader"), std::string::npos);
}

TEST(FollowerTree, RefusesCyclesUnknownLeadersAndDuplicates) {
  FormationParams params;
  params.shape = FormationShape::custom;
  params.followers = {{"a", {-2.0, 0.0}, "leader"}, {"b", {-2.0, 0.0}, "c"}, {"c", {-2.0, 0.0}, "b"}};
  std::string message = refusal(params);
  EXPECT_NE(message.find("the leaders of b, c form a cycle"), std::string::npos) << message;
  EXPECT_NE(message.find("formation.followers"), std::string::npos) << message;

  params.followers = {{"a", {-2.0, 0.0}, "leader"}, {"b", {-2.0, 0.0}, "ghost"}};
  message = refusal(params);
  EXPECT_NE(message.find("ghost"), std::string::npos) << message;
  EXPECT_NE(message.find("formation.followers[1].leader"), std::string::npos) << message;

  params.followers = {{"a", {-2.0, 0.0}, "leader"}, {"a", {-4.0, 0.0}, "leader"}};
  message = refusal(params);
  EXPECT_NE(message.find("\"a\""), std::string::npos) << message;
  EXPECT_NE(message.find("formation.followers[1].name"), std::string::npos) << message;

  params.followers = {{"leader", {-2.0, 0.0}, "leader"}};
  EXPECT_NE(refusal(params).find("formation.followers[0].name"), std::string::npos);

  // A self-loop is a cycle too, and make_plan refuses the same way.
  PlanningParams planning;
  planning.formation.shape = FormationShape::custom;
  planning.formation.followers = {{"solo", {-2.0, 0.0}, "solo"}};
  EXPECT_THROW(static_cast<void>(make_plan(planning)), ParameterError);
}

TEST(FollowerTree, FollowersOfFollowersComposeTheTransforms) {
  // leader → a → b → c, listed out of order: the plan orders each robot after its own leader.
  PlanningParams params = default_params();
  params.leader.goal = {40.0, 10.0, deg_to_rad(40.0)};  // a short S-bend: a quarter of the default's samples
  params.leader.max_speed = 2.0;
  params.formation.shape = FormationShape::custom;
  params.formation.followers = {{"c", {-1.5, 0.5}, "b"}, {"a", {-3.0, 1.0}, "leader"}, {"b", {-2.0, -1.0}, "a"}};
  const Plan plan = make_plan(params);
  ASSERT_EQ(plan.robots.size(), 4U);
  ASSERT_TRUE(plan.index_of("leader") && plan.index_of("a") && plan.index_of("b") && plan.index_of("c"));
  EXPECT_LT(*plan.index_of("leader"), *plan.index_of("a"));
  EXPECT_LT(*plan.index_of("a"), *plan.index_of("b"));
  EXPECT_LT(*plan.index_of("b"), *plan.index_of("c"));
  EXPECT_FALSE(plan.index_of("nobody").has_value());
  const double dt = params.dt;
  const std::vector<SampledRobot> samples = sample_plan(plan);
  for (const char* name : {"a", "b", "c"}) {
    const std::size_t child_index = plan.index_of(name).value();
    const RobotPlan& child = plan.robots[child_index];
    ASSERT_EQ(child.parent_index, plan.index_of(child.parent));
    const std::vector<ReferenceState>& child_states = samples[child_index].states;
    const std::vector<ReferenceState>& parent_states = samples[plan.index_of(child.parent).value()].states;
    for (std::size_t k = 0; k < plan.times.size(); ++k) {
      // Eq (15) applied to the parent's own pose: p_child = p_parent + R(θ_parent)·offset.
      const Eigen::Vector2d expected =
          position_of(parent_states[k]) + rotation(parent_states[k].heading) * child.offset;
      ASSERT_LT((position_of(child_states[k]) - expected).norm(), kGeometryTolerance) << name << " t " << plan.times[k];
    }
    // The composed velocities are still the derivatives of the composed positions.
    for (std::size_t k = 2; k + 3 < plan.times.size(); ++k) {
      if (near_phase_change(plan.profile(), plan.times[k], 3.0 * dt)) continue;
      const auto& s = child_states;
      const Eigen::Vector2d d1 = (position_of(s[k + 1]) - position_of(s[k - 1])) / (2.0 * dt);
      const Eigen::Vector2d d2 = (position_of(s[k + 2]) - position_of(s[k - 2])) / (4.0 * dt);
      const Eigen::Vector2d velocity = (4.0 * d1 - d2) / 3.0;
      const Eigen::Vector2d exact(s[k].v * std::cos(s[k].heading), s[k].v * std::sin(s[k].heading));
      ASSERT_LT((exact - velocity).norm(), 1e-4) << name << " t " << plan.times[k];
      const double w1 = wrap_angle(s[k + 1].heading - s[k - 1].heading) / (2.0 * dt);
      const double w2 = wrap_angle(s[k + 2].heading - s[k - 2].heading) / (4.0 * dt);
      // α of an inner frame is itself a numerical derivative inside the planner: a looser bound.
      ASSERT_NEAR(s[k].omega, (4.0 * w1 - w2) / 3.0, 1e-4) << name << " t " << plan.times[k];
    }
  }
}

TEST(FollowerReference, AtRestTheHeadingFollowsTheAcceleration) {
  // At t = 0 the leader is at rest and accelerating along its heading; a follower's reference heading
  // is the direction it is about to move in.
  const Plan& plan = default_plan();
  const std::vector<SampledRobot> samples = sample_plan(plan);
  for (std::size_t r = 0; r < plan.robots.size(); ++r) {
    const RobotPlan& robot = plan.robots[r];
    const ReferenceState& s0 = samples[r].states.front();
    const ReferenceState& s1 = samples[r].states[1];
    EXPECT_EQ(s0.v, 0.0) << robot.name;
    const Eigen::Vector2d moved = position_of(s1) - position_of(s0);
    EXPECT_LT(std::abs(wrap_angle(s0.heading - std::atan2(moved.y(), moved.x()))), 1e-3) << robot.name;
  }
}

TEST(FollowerReference, FromGeometryAgreesWithTheTimeFormWhileMoving) {
  // One reference by two formulas: from a point's time derivatives, and from its derivatives along the
  // leader's arc length scaled by the leader's v and a (at_speed). Random points, speeds, accelerations.
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  constexpr double kWheelBase = 0.5;
  for (int trial = 0; trial < 1000; ++trial) {
    FrameMotion point;
    point.position = {50.0 * unit(rng), 50.0 * unit(rng)};
    point.velocity = {2.0 * unit(rng), 2.0 * unit(rng)};
    point.acceleration = {unit(rng), unit(rng)};
    const double forward = 3.0 * unit(rng);
    const double v = 0.05 + 2.0 * std::abs(unit(rng));
    const double a = unit(rng);
    const ReferenceState along = reference_from_geometry(1.0, point, forward, 0.0, v, a, kWheelBase);
    const ReferenceState timed = reference_from_motion(1.0, at_speed(point, v, a), forward, 0.0, kWheelBase);
    const double scale = 1.0 + std::abs(timed.omega) + std::abs(timed.curvature) + std::abs(timed.accel);
    EXPECT_EQ(along.x, timed.x);
    EXPECT_EQ(along.y, timed.y);
    EXPECT_LT(std::abs(wrap_angle(along.heading - timed.heading)), 1e-12) << trial;
    EXPECT_NEAR(along.v, timed.v, 1e-12 * scale) << trial;
    EXPECT_NEAR(along.omega, timed.omega, 1e-12 * scale) << trial;
    EXPECT_NEAR(along.curvature, timed.curvature, 1e-10 * scale) << trial;
    EXPECT_NEAR(along.accel, timed.accel, 1e-12 * scale) << trial;
    EXPECT_NEAR(along.v_left, timed.v_left, 1e-12 * scale) << trial;
    EXPECT_NEAR(along.v_right, timed.v_right, 1e-12 * scale) << trial;
  }
  // At rest it keeps the direction the point moves in and does not turn.
  FrameMotion point;
  point.velocity = {0.0, -0.7};
  point.acceleration = {0.3, 0.0};
  const ReferenceState rest = reference_from_geometry(0.0, point, 0.0, 0.2, 0.0, 0.5, kWheelBase);
  EXPECT_NEAR(rest.heading, -std::numbers::pi / 2.0, 1e-15);
  EXPECT_EQ(rest.v, 0.0);
  EXPECT_EQ(rest.omega, 0.0);
  EXPECT_NEAR(rest.accel, 0.35, 1e-15);
  // A point at the frame's centre of rotation turns on the spot with the frame.
  const ReferenceState spot = reference_from_geometry(0.0, FrameMotion{}, 0.4, 0.2, 1.5, 0.0, kWheelBase);
  EXPECT_NEAR(spot.heading, 0.4, 1e-15);
  EXPECT_EQ(spot.v, 0.0);
  EXPECT_NEAR(spot.omega, 0.3, 1e-15);
}

TEST(FrameMotionAt, EveryRobotsRatesAreTheDerivativesOfItsMotion) {
  // What a robot tells its followers: its frame's velocity, ω and α, against central differences of its
  // positions, headings and ω over time, for every robot of a depth-3 tree, up to the plan's last instant.
  PlanningParams params = default_params();
  params.leader.goal = {40.0, 10.0, deg_to_rad(40.0)};
  params.formation.shape = FormationShape::custom;
  params.formation.followers = {{"a", {-3.0, 1.0}, "leader"}, {"b", {-2.0, -1.0}, "a"}, {"c", {-1.5, 0.5}, "b"}};
  const Plan plan = make_plan(params);
  const double end = plan.leader.duration();
  constexpr double h = 1e-4;  // s
  std::mt19937_64 rng(kSeed + 7);
  std::uniform_real_distribution<double> time(h, end - h);
  const auto near_kink = [&](double t) {
    return std::abs(t - plan.profile().accel_time()) < 2.0 * h || std::abs(t - plan.profile().cruise_end()) < 2.0 * h;
  };
  for (int trial = 0; trial < 200; ++trial) {
    // The first two at the ends, where the formation starts from and comes to rest.
    const double t = trial == 0 ? h : (trial == 1 ? end - h : time(rng));
    if (near_kink(t)) continue;
    for (std::size_t r = 0; r < plan.robots.size(); ++r) {
      const FrameMotion before = frame_motion_at(plan, r, t - h);
      const FrameMotion now = frame_motion_at(plan, r, t);
      const FrameMotion after = frame_motion_at(plan, r, t + h);
      const std::string& name = plan.robots[r].name;
      EXPECT_LT(((after.position - before.position) / (2.0 * h) - now.velocity).norm(), 1e-6) << name << " t " << t;
      EXPECT_NEAR(wrap_angle(after.heading - before.heading) / (2.0 * h), now.omega, 1e-6) << name << " t " << t;
      EXPECT_NEAR((after.omega - before.omega) / (2.0 * h), now.alpha, 1e-5) << name << " t " << t;
      EXPECT_EQ(now.heading, reference_at(plan, r, t).heading) << name;
    }
  }
  for (std::size_t r = 0; r < plan.robots.size(); ++r) {
    const FrameMotion held = frame_motion_at(plan, r, end + 1.0);
    EXPECT_EQ(held.velocity.norm(), 0.0) << plan.robots[r].name;
    EXPECT_EQ(held.omega, 0.0) << plan.robots[r].name;
    EXPECT_EQ(held.alpha, 0.0) << plan.robots[r].name;
  }
}

TEST(MakePlan, RefusesInvalidScenarios) {
  PlanningParams params;
  params.dt = 0.0;
  EXPECT_THROW(static_cast<void>(make_plan(params)), ParameterError);
  params = {};
  params.leader.goal = {params.leader.start.x, params.leader.start.y, 0.0};
  try {
    static_cast<void>(make_plan(params));
    FAIL();
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), "leader.goal");
  }
}

// ---------------------------------------------------------------------------------------------
// A plan as a function: the sampler, the paper's velocities at a sample, the sample-by-sample
// violations and the plan's own summary, each against an independent evaluation (support/sampled_plan.hpp)

// The same bits, or with `tolerance` > 0 within it relative to the larger magnitude (or 1).
bool agree(double a, double b, double tolerance) {
  if (tolerance == 0.0) return same_bits(a, b);
  return std::abs(a - b) <= tolerance * std::max({1.0, std::abs(a), std::abs(b)});
}

using NamedPair = std::pair<const char*, std::pair<double, double>>;

// The first of `fields` whose two values disagree, named with both values; empty when none does.
std::string first_disagreement(std::initializer_list<NamedPair> fields, double tolerance) {
  for (const auto& [name, values] : fields) {
    if (!agree(values.first, values.second, tolerance)) {
      return std::string(name) + ": " + format_value(values.first) + " vs " + format_value(values.second);
    }
  }
  return "";
}

// The first field in which two states differ bit for bit, with both values; empty when none does.
std::string state_difference(const ReferenceState& a, const ReferenceState& b, double tolerance = 0.0) {
  return first_disagreement({{"t", {a.t, b.t}},
                             {"x", {a.x, b.x}},
                             {"y", {a.y, b.y}},
                             {"heading", {a.heading, b.heading}},
                             {"v", {a.v, b.v}},
                             {"omega", {a.omega, b.omega}},
                             {"curvature", {a.curvature, b.curvature}},
                             {"v_left", {a.v_left, b.v_left}},
                             {"v_right", {a.v_right, b.v_right}},
                             {"accel", {a.accel, b.accel}}},
                            tolerance);
}

std::string paper_difference(const PaperVelocity& a, const PaperVelocity& b, double tolerance = 0.0) {
  return first_disagreement({{"v", {a.v, b.v}},
                             {"omega", {a.omega, b.omega}},
                             {"v_left", {a.v_left, b.v_left}},
                             {"v_right", {a.v_right, b.v_right}}},
                            tolerance);
}

// Values within `tolerance` (relative, at least 1 absolute): the plan's pass against references' exact values.
std::string violations_difference(const std::vector<Violation>& a, const std::vector<Violation>& b,
                                  double tolerance = 0.0) {
  if (a.size() != b.size()) return std::to_string(a.size()) + " violations vs " + std::to_string(b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].kind != b[i].kind)
      return "violation " + std::to_string(i) + ": " + to_string(a[i].kind) + " vs " + to_string(b[i].kind);
    const std::array<std::pair<const char*, std::pair<double, double>>, 5> fields{{
        {"first_time_s", {a[i].first_time_s, b[i].first_time_s}},
        {"first_value", {a[i].first_value, b[i].first_value}},
        {"worst_time_s", {a[i].worst_time_s, b[i].worst_time_s}},
        {"worst_value", {a[i].worst_value, b[i].worst_value}},
        {"limit", {a[i].limit, b[i].limit}},
    }};
    for (const auto& [name, values] : fields) {
      const bool time = std::string_view(name).ends_with("_s");
      const double allowed = time ? 0.0 : tolerance * std::max(1.0, std::abs(values.second));
      if (!(same_bits(values.first, values.second) || std::abs(values.first - values.second) <= allowed)) {
        return to_string(a[i].kind) + " " + name + ": " + format_value(values.first) + " vs " +
               format_value(values.second);
      }
    }
  }
  return "";
}

// The formations the function-of-a-plan tests run on: the paper's triangle, a 3-column grid of 12 robots
// and a depth-3 tree on a hermite path, each short enough for a brute-force evaluation of every sample.
struct NamedParams {
  std::string label;
  PlanningParams params;
};

std::vector<NamedParams> function_formations() {
  std::vector<NamedParams> formations;
  PlanningParams triangle = default_params();
  formations.push_back({"triangle", triangle});
  PlanningParams grid = default_params();
  grid.leader.goal = {60.0, 20.0, deg_to_rad(50.0)};
  grid.formation.shape = FormationShape::grid;
  grid.formation.count = 11;  // followers: 12 robots with the leader
  grid.formation.columns = 3;
  grid.formation.spacing = 2.0;
  formations.push_back({"grid of 12", grid});
  // leader ← a ← {b, c}, c ← d (tests/planning/test_plan_queries.cpp), listed out of order.
  PlanningParams tree = default_params();
  tree.leader.path = PathKind::hermite;
  tree.leader.goal = {40.0, 10.0, deg_to_rad(40.0)};
  tree.formation.shape = FormationShape::custom;
  tree.formation.followers = {
      {"d", {-5.0, 0.0}, "c"}, {"a", {-5.0, 0.0}, "leader"}, {"b", {-5.0, 3.0}, "a"}, {"c", {-5.0, -3.0}, "a"}};
  formations.push_back({"tree", tree});
  return formations;
}

// The sampler's inversion is warm-started (ArcLengthCursor), reference_at's exact: the same arc length to
// 1e-12 m, so every field agrees to a relative 1e-9.
constexpr double kSamplerTolerance = 1e-9;
// The paper's follower velocities difference those positions over 1 cm: their rounding is 1e-12 m / (1 cm)².
constexpr double kPaperTolerance = 1e-6;

TEST(PlanSampler, EqualsReferenceAtAtEveryTimeAndBeyondTheEnds) {
  for (const auto& [label, params] : function_formations()) {
    const Plan plan = make_plan(params);
    ASSERT_GE(plan.robots.size(), 3U) << label;
    if (label == "grid of 12") {
      ASSERT_EQ(plan.robots.size(), 12U);
    }
    if (label == "tree") {
      ASSERT_EQ(plan.depth_of(plan.index_of("d").value()), 3U);
    }
    const double end = plan.leader.duration();
    ASSERT_EQ(plan.times.back(), end) << label;
    std::vector<double> times;
    for (std::size_t k = 0; k < plan.times.size(); ++k) times.push_back(plan.times[k]);
    // Past the end (holding at the goal) and before 0 (at rest at the start), and seeded random times in
    // between, out of order: what the sampler keeps from one call to the next changes no value beyond rounding.
    for (const double t : {end + 1e-9, end + 0.5 * params.dt, end + 1.0, end + 100.0, -1e-9, -0.05, -3.0}) {
      times.push_back(t);
    }
    std::mt19937_64 rng(kSeed + 20);
    std::uniform_real_distribution<double> anywhere(-1.0, end + 1.0);
    for (int i = 0; i < 50; ++i) times.push_back(anywhere(rng));
    times.push_back(plan.times[0]);  // a time again, after the others
    PlanSampler sampler(plan);
    for (const double t : times) {
      const std::vector<ReferenceState>& all = sampler.at(t);
      ASSERT_EQ(all.size(), plan.robots.size()) << label;
      for (std::size_t r = 0; r < plan.robots.size(); ++r) {
        const ReferenceState expected = reference_at(plan, r, t);
        ASSERT_EQ(state_difference(all[r], expected, kSamplerTolerance), "")
            << label << ", " << plan.robots[r].name << " at t = " << format_value(t);
      }
    }
  }
}

// What the simulator's threads do with the sampler: prepare(t), then fill() over ranges of robots in any
// order (here from the last range to the first, and ranges of seeded random lengths) gives at(t)'s bits.
TEST(PlanSampler, PreparedAndFilledInRangesInAnyOrderEqualsAtToTheBit) {
  for (const auto& [label, params] : function_formations()) {
    const Plan plan = make_plan(params);
    const std::size_t robots = plan.robots.size();
    PlanSampler whole(plan);
    PlanSampler parted(plan);
    std::mt19937_64 rng(kSeed + 21);
    std::uniform_real_distribution<double> anywhere(-1.0, plan.leader.duration() + 1.0);
    std::uniform_int_distribution<std::size_t> length(1, robots);
    for (int i = 0; i < 40; ++i) {
      const double t = i == 0 ? 0.0 : anywhere(rng);
      const std::vector<ReferenceState> expected = whole.at(t);
      parted.prepare(t);
      std::vector<std::pair<std::size_t, std::size_t>> ranges;
      for (std::size_t begin = 0; begin < robots;) {
        const std::size_t end = std::min(robots, begin + length(rng));
        ranges.emplace_back(begin, end);
        begin = end;
      }
      for (auto range = ranges.rbegin(); range != ranges.rend(); ++range) parted.fill(range->first, range->second);
      const std::vector<ReferenceState>& got = parted.references();
      ASSERT_EQ(got.size(), robots) << label;
      for (std::size_t r = 0; r < robots; ++r) {
        ASSERT_EQ(state_difference(got[r], expected[r], 0.0), "")
            << label << ", " << plan.robots[r].name << " at t = " << format_value(t);
      }
      std::vector<FrameMotion> whole_frames, parted_frames;
      ASSERT_EQ(whole.parent_frames(whole_frames), parted.parent_frames(parted_frames)) << label;
      ASSERT_EQ(whole_frames.size(), parted_frames.size()) << label;
      for (std::size_t r = 0; r < whole_frames.size(); ++r) {
        EXPECT_EQ(whole_frames[r].position, parted_frames[r].position) << label << ", " << r;
        EXPECT_EQ(whole_frames[r].velocity, parted_frames[r].velocity) << label << ", " << r;
        EXPECT_EQ(whole_frames[r].heading, parted_frames[r].heading) << label << ", " << r;
      }
    }
  }
}

// A cubic, Hermite or quintic leader path (by trial) to a random goal, the last two through a random waypoint.
void random_leader_path(std::mt19937& random, int trial, PlanningParams& params) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  params.leader.path = std::array{PathKind::cubic, PathKind::hermite, PathKind::quintic}[trial % 3];
  params.leader.goal = {40.0 + 40.0 * unit(random), -20.0 + 40.0 * unit(random), deg_to_rad(-50.0 + 100.0 * unit(random))};
  if (params.leader.path != PathKind::cubic) {
    params.leader.waypoints = {{0.5 * params.leader.goal.x, params.leader.goal.y + 10.0 * (unit(random) - 0.5),
                                std::nullopt}};
  }
}

// The pass's states (PassSampler) against PlanSampler's exact ones at every sample: random trees of followers
// up to four deep on random cubic, hermite and quintic paths, the formations above and a tree that reshapes.
// Positions within kPassTolerance m, speeds within kPassTolerance of max(1, |v|) m/s down to two levels (and
// the trees' rounding below them); at(t) is sample(k) to the bit, and both count the same frames.
TEST(PassSampler, AgreesWithPlanSamplerOnRandomTreesAndPaths) {
  std::mt19937 random(20261225);
  std::vector<NamedParams> cases = function_formations();
  PlanningParams reshaping = default_params();
  reshaping.formation.shape = FormationShape::custom;
  reshaping.formation.followers = {{"left", {-8.0, 5.0}, "leader"}, {"right", {-8.0, -5.0}, "leader"},
                                   {"tail", {0.0, 2.5}, "left"}};
  reshaping.formation.transitions = {{30.0, std::nullopt, {ShapeSpec::Kind::column, {}}},
                                     {70.0, std::nullopt, {ShapeSpec::Kind::formation, {}}}};
  cases.push_back({"reshaping tree", reshaping});
  for (int trial = 0; trial < 12; ++trial) {
    PlanningParams params = default_params();
    random_leader_path(random, trial, params);
    params.formation.shape = FormationShape::custom;
    params.formation.followers =
        test_support::random_tree(random, 2 + static_cast<std::size_t>(trial % 8), 1 + trial % 4, 4.0);
    cases.push_back({"trial " + std::to_string(trial), params});
  }
  for (const auto& [label, params] : cases) {
    const Plan plan = make_plan(params);
    PlanSampler exact(plan);
    PassSampler pass(plan);
    PassSampler single(plan);
    for (std::size_t k = 0; k < plan.times.size(); ++k) {
      const std::vector<ReferenceState> want = exact.at(plan.times[k]);
      const std::vector<ReferenceState> got = pass.sample(k);
      const std::vector<ReferenceState>& alone = single.at(plan.times[k]);
      for (std::size_t r = 0; r < plan.robots.size(); ++r) {
        const auto where = [&] { return label + ", " + plan.robots[r].name + " at t = " + format_value(want[r].t); };
        ASSERT_EQ(got[r].t, want[r].t) << where();
        ASSERT_NEAR(got[r].x, want[r].x, kPassTolerance) << where();
        ASSERT_NEAR(got[r].y, want[r].y, kPassTolerance) << where();
        // A robot d levels down turns with θ'' differenced over 1 mm of s at each level above it, which makes
        // the rounding of either sampler up to 300 times larger per level beyond the second (measured: 1e-11,
        // 6e-9 and 2e-6 m/s at depths 2, 3 and 4); the exact references carry as much of it as the pass.
        const double depth = static_cast<double>(plan.depth_of(r));
        const double speed_tolerance = kPassTolerance * std::pow(300.0, std::max(0.0, depth - 2.0));
        const double scale = speed_tolerance * std::max(1.0, std::abs(want[r].v));
        ASSERT_NEAR(got[r].v, want[r].v, scale) << where();
        ASSERT_NEAR(got[r].v_left, want[r].v_left, scale) << where();
        ASSERT_NEAR(got[r].v_right, want[r].v_right, scale) << where();
        ASSERT_TRUE(same_bits(alone[r].x, got[r].x) && same_bits(alone[r].v_left, got[r].v_left)) << where();
      }
    }
    EXPECT_EQ(pass.frames(), exact.frames()) << label;
  }
}

// A tree's frames made for blocks of 16 samples (PassSampler's lanes, vectorised) against one sample at a time
// (TreeFrames): the same formulas, so the same bits, on random trees up to 12 deep on random paths, whose
// robots' frames are kept while other branches reuse slots. The frames counted are the same.
TEST(PassSampler, TreeBlocksEqualOneSampleAtATimeToTheBit) {
  std::mt19937 random(20261226);
  for (int trial = 0; trial < 10; ++trial) {
    PlanningParams params = default_params();
    random_leader_path(random, trial, params);
    params.formation.shape = FormationShape::custom;
    const std::size_t depth = trial % 2 == 0 ? 12 : 1 + static_cast<std::size_t>(trial % 4);
    params.formation.followers = test_support::random_tree(random, 3 + static_cast<std::size_t>(trial % 9), depth, 4.0);
    const Plan plan = make_plan(params);
    PassSampler blocks(plan);
    PassSampler single(plan, false);
    for (std::size_t k = 0; k < plan.times.size(); ++k) {
      const std::vector<ReferenceState>& got = blocks.sample(k);
      const std::vector<ReferenceState>& want = single.sample(k);
      for (std::size_t r = 0; r < plan.robots.size(); ++r) {
        const auto where = [&] {
          return "trial " + std::to_string(trial) + ", " + plan.robots[r].name + " at t = " + format_value(want[r].t);
        };
        ASSERT_TRUE(same_bits(got[r].t, want[r].t) && same_bits(got[r].x, want[r].x) &&
                    same_bits(got[r].y, want[r].y) && same_bits(got[r].v, want[r].v) &&
                    same_bits(got[r].omega, want[r].omega) && same_bits(got[r].v_left, want[r].v_left) &&
                    same_bits(got[r].v_right, want[r].v_right))
            << where();
      }
    }
    EXPECT_EQ(blocks.frames(), single.frames()) << trial;
  }
}

// The frames a PlanSampler made its references from are parent_frames_at's, to the bit, within the plan's
// duration; outside it (and for a formation with no follower of a follower) it has none to give.
TEST(PlanSampler, ParentFramesAreParentFramesAtToTheBit) {
  std::mt19937 random(20261227);
  for (int trial = 0; trial < 6; ++trial) {
    PlanningParams params = default_params();
    params.formation.shape = FormationShape::custom;
    params.formation.followers = test_support::random_tree(random, 3 + static_cast<std::size_t>(trial), 1 + trial % 4, 4.0);
    const Plan plan = make_plan(params);
    const bool tree = std::any_of(plan.robots.begin(), plan.robots.end(),
                                  [](const RobotPlan& robot) { return robot.parent_index.value_or(0) != 0; });
    PlanSampler sampler(plan);
    std::vector<FrameMotion> frames;
    EXPECT_FALSE(sampler.parent_frames(frames)) << "before any time, trial " << trial;
    const double duration = plan.leader.duration();
    for (const double t : {0.0, 0.37 * duration, duration, duration + 1.0}) {
      static_cast<void>(sampler.at(t));
      const bool made = sampler.parent_frames(frames);
      ASSERT_EQ(made, tree && t <= duration) << "trial " << trial << " at t = " << t;
      if (!made) continue;
      const std::vector<FrameMotion> want = parent_frames_at(plan, t);
      ASSERT_EQ(frames.size(), want.size());
      for (std::size_t r = 0; r < want.size(); ++r) {
        const auto bits = [](const FrameMotion& m) {
          return std::array{m.position.x(), m.position.y(), m.velocity.x(), m.velocity.y(), m.acceleration.x(),
                            m.acceleration.y(), m.heading, m.omega, m.alpha};
        };
        const auto got_bits = bits(frames[r]);
        const auto want_bits = bits(want[r]);
        for (std::size_t i = 0; i < got_bits.size(); ++i) {
          ASSERT_TRUE(same_bits(got_bits[i], want_bits[i])) << "trial " << trial << ", robot " << r << ", field " << i;
        }
      }
    }
  }
}

TEST(PaperVelocityAt, EqualsTheTableOfEverySample) {
  for (const auto& [label, params] : function_formations()) {
    const Plan plan = make_plan(params);
    const std::vector<SampledRobot> samples = sample_plan(plan);
    ASSERT_EQ(samples.size(), plan.robots.size()) << label;
    for (std::size_t r = 0; r < plan.robots.size(); ++r) {
      ASSERT_EQ(samples[r].paper.size(), plan.times.size()) << label;
      for (std::size_t k = 0; k < plan.times.size(); ++k) {  // k = 0 and the last (a reused radius) included
        ASSERT_EQ(paper_difference(paper_velocity_at(plan, r, k), samples[r].paper[k], kPaperTolerance), "")
            << label << ", " << plan.robots[r].name << " at sample " << k << " of " << plan.times.size();
      }
      if (r > 0) {  // the followers' first sample has no speed yet; the table is not all zeros
        EXPECT_EQ(paper_velocity_at(plan, r, 0).v, 0.0) << label;
        EXPECT_GT(paper_velocity_at(plan, r, plan.times.size() / 2).v, 0.0) << label;
      }
    }
  }
}

// Random hand-made state sequences: wheels and speeds around and over the limits (a few exactly at a
// limit or a hair above it, inside the tracker's tolerance), times increasing with some repeated.
std::vector<ReferenceState> random_states(std::mt19937_64& rng, const RobotParams& limits) {
  std::uniform_int_distribution<int> length(0, 60);
  std::uniform_real_distribution<double> wheel(-1.8 * limits.max_wheel_speed, 1.8 * limits.max_wheel_speed);
  std::uniform_real_distribution<double> speed(-0.5, 2.0);
  std::uniform_real_distribution<double> step(0.01, 0.5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const auto special = [&](double value) {
    const double u = unit(rng);
    if (u < 0.05) return limits.max_wheel_speed;
    if (u < 0.08) return -limits.max_wheel_speed - 0.5e-9;
    if (u < 0.10) return 0.0;
    return value;
  };
  std::vector<ReferenceState> states(static_cast<std::size_t>(length(rng)));
  double t = unit(rng) < 0.5 ? 0.0 : step(rng);
  for (std::size_t k = 0; k < states.size(); ++k) {
    if (k > 0 && unit(rng) >= 0.15) t += step(rng);  // else the time repeats
    states[k].t = t;
    states[k].v_left = special(wheel(rng));
    states[k].v_right = special(wheel(rng));
    states[k].v = unit(rng) < 0.05 ? -0.5e-9 : speed(rng);
    // A run of equal states now and then: accelerations of zero, and equal worst values.
    if (k > 0 && unit(rng) < 0.1) {
      const double time = states[k].t;
      states[k] = states[k - 1];
      states[k].t = time;
    }
  }
  return states;
}

// The violations of a sequence as docs/design.md, defect 7 defines them, by a scan of the whole sequence:
// a value beyond its limit by more than 1e-9; the first such sample, and the first of the worst.
std::vector<Violation> brute_force_violations(const std::vector<ReferenceState>& states, const RobotParams& limits) {
  constexpr double kTolerance = 1e-9;
  const std::vector<WheelSpeeds> accelerations = wheel_accelerations(states);
  std::array<std::optional<Violation>, 3> found;
  const auto scan = [&](ViolationKind kind, double limit, const auto& value_of, const auto& breaks, const auto& worse) {
    for (std::size_t k = 0; k < states.size(); ++k) {
      const double value = value_of(k);
      if (!breaks(value)) continue;
      std::optional<Violation>& v = found[static_cast<std::size_t>(kind)];
      if (!v) {
        v = Violation{kind, states[k].t, value, states[k].t, value, limit};
      } else if (worse(value, v->worst_value)) {
        v->worst_time_s = states[k].t;
        v->worst_value = value;
      }
    }
  };
  scan(
      ViolationKind::wheel_speed, limits.max_wheel_speed,
      [&](std::size_t k) { return std::max(std::abs(states[k].v_left), std::abs(states[k].v_right)); },
      [&](double value) { return value > limits.max_wheel_speed + kTolerance; },
      [](double value, double worst) { return value > worst; });
  scan(
      ViolationKind::reverse, 0.0, [&](std::size_t k) { return states[k].v; },
      [&](double value) { return value < -kTolerance; }, [](double value, double worst) { return value < worst; });
  scan(
      ViolationKind::wheel_accel, limits.max_wheel_accel,
      [&](std::size_t k) { return std::max(std::abs(accelerations[k].left), std::abs(accelerations[k].right)); },
      [&](double value) { return value > limits.max_wheel_accel + kTolerance; },
      [](double value, double worst) { return value > worst; });
  std::vector<Violation> violations;
  for (const std::optional<Violation>& v : found) {
    if (v) violations.push_back(*v);
  }
  return violations;
}

TEST(ViolationTracker, OneByOneEqualsFindViolationsOnTheWholeSequence) {
  std::mt19937_64 rng(kSeed + 21);
  std::uniform_real_distribution<double> limit(0.5, 2.0);
  int with_violations = 0;
  std::set<ViolationKind> kinds_seen;
  for (int trial = 0; trial < 500; ++trial) {
    RobotParams limits;
    limits.max_wheel_speed = limit(rng);
    limits.max_wheel_accel = 2.0 * limit(rng);
    const std::vector<ReferenceState> states = random_states(rng, limits);
    ViolationTracker tracker(limits);
    EXPECT_TRUE(tracker.violations().empty()) << trial;
    for (std::size_t k = 0; k < states.size(); ++k) {
      tracker.add(states[k]);
      // After every sample, what the prefix so far breaks.
      const std::vector<ReferenceState> prefix(states.begin(), states.begin() + static_cast<std::ptrdiff_t>(k + 1));
      ASSERT_EQ(violations_difference(tracker.violations(), find_violations(prefix, limits)), "")
          << "trial " << trial << " after sample " << k;
    }
    const std::vector<Violation> whole = find_violations(states, limits);
    ASSERT_EQ(violations_difference(tracker.violations(), whole), "") << "trial " << trial;
    ASSERT_EQ(violations_difference(whole, brute_force_violations(states, limits)), "") << "trial " << trial;
    for (std::size_t i = 1; i < whole.size(); ++i) EXPECT_LT(whole[i - 1].kind, whole[i].kind) << trial;
    if (!whole.empty()) ++with_violations;
    for (const Violation& v : whole) kinds_seen.insert(v.kind);
  }
  // The draws break every limit, and not every sequence breaks one.
  EXPECT_EQ(kinds_seen.size(), 3U);
  EXPECT_GT(with_violations, 100);
  EXPECT_LT(with_violations, 500);
}

TEST(PlanSummary, SpeedsAndViolationsAreABruteForceScanOfTheSampledReferences) {
  int infeasible = 0;
  int feasible = 0;
  int scaled = 0;
  for (const TimeScaling scaling : {TimeScaling::none, TimeScaling::automatic}) {
    for (const auto& [label, base] : function_formations()) {
      // A wheel limit halfway between the leader's fastest wheel and the fastest follower's: the outer
      // followers break it in the turns, the leader does not.
      const Plan unlimited = make_plan(base);
      double follower_wheel = 0.0;
      for (std::size_t r = 1; r < unlimited.robots.size(); ++r) {
        follower_wheel = std::max(follower_wheel, unlimited.robots[r].max_wheel_speed);
      }
      const double leader_wheel = unlimited.robots[0].max_wheel_speed;
      ASSERT_GT(follower_wheel, leader_wheel + 0.05) << label;
      const double tight_limit = 0.5 * (leader_wheel + follower_wheel);
      for (const bool tight : {false, true}) {
        PlanningParams params = base;
        params.leader.time_scaling = scaling;
        if (tight) params.robot.max_wheel_speed = tight_limit;
        const std::string name = label + (tight ? ", max_wheel_speed " + format_value(tight_limit) : "") +
                                 (scaling == TimeScaling::automatic ? ", time_scaling auto" : "");
        const Plan plan = make_plan(params);
        const std::vector<SampledRobot> samples = sample_plan(plan);
        if (tight && scaling == TimeScaling::none) {
          for (const Violation& v : plan.robots[0].violations) EXPECT_NE(v.kind, ViolationKind::wheel_speed) << name;
        }
        bool any_violation = false;
        for (std::size_t r = 0; r < plan.robots.size(); ++r) {
          const RobotPlan& robot = plan.robots[r];
          double max_speed = 0.0;
          double max_wheel = 0.0;
          for (const ReferenceState& s : samples[r].states) {
            max_speed = std::max(max_speed, std::abs(s.v));
            max_wheel = std::max({max_wheel, std::abs(s.v_left), std::abs(s.v_right)});
          }
          EXPECT_NEAR(robot.max_speed, max_speed, kPassTolerance) << name << ", " << robot.name;
          EXPECT_NEAR(robot.max_wheel_speed, max_wheel, kPassTolerance) << name << ", " << robot.name;
          EXPECT_EQ(violations_difference(robot.violations, find_violations(samples[r].states, params.robot),
                                          kPassTolerance),
                    "")
              << name << ", " << robot.name;
          any_violation = any_violation || !robot.violations.empty();
        }
        (any_violation ? infeasible : feasible) += 1;
        if (plan.time_scaling.applied) ++scaled;
        // The tight limit breaks the unscaled plans of every formation; time scaling is what it takes.
        if (tight && scaling == TimeScaling::none) {
          EXPECT_TRUE(any_violation) << name;
        }
        if (tight && scaling == TimeScaling::automatic) {
          EXPECT_TRUE(plan.time_scaling.applied) << name;
        }
        if (!tight && scaling == TimeScaling::none) {
          EXPECT_FALSE(any_violation) << name;
        }
      }
    }
  }
  EXPECT_GE(infeasible, 3);
  EXPECT_GE(feasible, 3);
  EXPECT_GE(scaled, 3);
}

}  // namespace
}  // namespace formation
