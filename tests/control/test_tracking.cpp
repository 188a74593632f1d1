// Kanayama tracking (tracking.hpp): the error in the robot's frame, the law at zero error, the
// closed loop's exponential convergence checked against the eigenvalues of its linearization, and the
// wheel-speed limit.

#include "formation/control/tracking.hpp"

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/core/kinematics.hpp"

namespace formation {
namespace {

constexpr std::uint64_t kSeed = 20240603;
constexpr int kRandomCases = 200;
constexpr double kRoundoff = 1e-12;  // [m, rad] on values of order 100

ReferenceState random_reference(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> position(-100.0, 100.0);
  std::uniform_real_distribution<double> heading(-std::numbers::pi, std::numbers::pi);
  std::uniform_real_distribution<double> speed(-1.5, 1.5);
  std::uniform_real_distribution<double> turn(-0.8, 0.8);
  ReferenceState r;
  r.x = position(rng);
  r.y = position(rng);
  r.heading = heading(rng);
  r.v = speed(rng);
  r.omega = turn(rng);
  r.accel = speed(rng);
  return r;
}

TEST(TrackingError, IsTheWorldErrorRotatedIntoTheRobotFrame) {
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> position(-50.0, 50.0);
  std::uniform_real_distribution<double> heading(-std::numbers::pi, std::numbers::pi);
  for (int i = 0; i < kRandomCases; ++i) {
    const Pose2 reference{position(rng), position(rng), heading(rng)};
    const Pose2 estimate{position(rng), position(rng), heading(rng)};
    // Independent: R(θ)ᵀ·(p_r − p) with Eigen's rotation, and the heading error by atan2 of the
    // relative rotation.
    const Eigen::Vector2d expected = Eigen::Rotation2Dd(estimate.heading).inverse() *
                                     Eigen::Vector2d(reference.x - estimate.x, reference.y - estimate.y);
    const double expected_heading =
        std::atan2(std::sin(reference.heading - estimate.heading), std::cos(reference.heading - estimate.heading));
    const TrackingError e = tracking_error(reference, estimate);
    EXPECT_NEAR(e.along, expected.x(), kRoundoff);
    EXPECT_NEAR(e.cross, expected.y(), kRoundoff);
    EXPECT_NEAR(e.heading, expected_heading, kRoundoff);
    EXPECT_GT(e.heading, -std::numbers::pi);
    EXPECT_LE(e.heading, std::numbers::pi);
  }
  // REP 103: a reference ahead and to the left of a robot facing +y is at positive along and cross.
  const TrackingError e = tracking_error({-1.0, 2.0, 0.0}, {0.0, 0.0, std::numbers::pi / 2});
  EXPECT_NEAR(e.along, 2.0, kRoundoff);
  EXPECT_NEAR(e.cross, 1.0, kRoundoff);
  EXPECT_NEAR(e.heading, -std::numbers::pi / 2, kRoundoff);
}

TEST(KanayamaControl, ZeroErrorGivesExactlyTheFeedforward) {
  std::mt19937_64 rng(kSeed);
  const TrackingGains gains{3.0, 2.0, 2.5};
  for (int i = 0; i < kRandomCases; ++i) {
    const ReferenceState r = random_reference(rng);
    const VelocityCommand command = kanayama_control(r, {r.x, r.y, r.heading}, gains);
    EXPECT_EQ(command.v, r.v);
    EXPECT_EQ(command.omega, r.omega);
  }
}

TEST(KanayamaControl, FeedbackTermsHaveTheSignsThatReduceTheError) {
  const TrackingGains gains;  // the defaults
  ReferenceState r;
  r.v = 1.0;
  r.omega = 0.1;
  // Reference 0.2 m ahead: speed up by k_x·0.2.
  EXPECT_NEAR(kanayama_control(r, {-0.2, 0.0, 0.0}, gains).v, 1.0 + gains.k_x * 0.2, kRoundoff);
  // Reference 0.2 m to the left: turn left by v_r·k_y·0.2.
  EXPECT_NEAR(kanayama_control(r, {0.0, -0.2, 0.0}, gains).omega, 0.1 + gains.k_y * 0.2, kRoundoff);
  // Reference heading 0.1 rad to the left: turn left by v_r·k_θ·sin 0.1, slow down to v_r·cos 0.1.
  const VelocityCommand turned = kanayama_control(r, {0.0, 0.0, -0.1}, gains);
  EXPECT_NEAR(turned.omega, 0.1 + gains.k_theta * std::sin(0.1), kRoundoff);
  EXPECT_NEAR(turned.v, std::cos(0.1), kRoundoff);
}

// The closed loop: the robot is a unicycle integrated by RK4 in the world frame with the law evaluated
// at every stage; the reference drives a constant (v_r, ω_r) arc, known in closed form. For constant
// (v_r, ω_r) the error dynamics are autonomous; linearized at zero error
//   ė = A·e,  A = [[−k_x, ω_r, 0], [−ω_r, 0, v_r], [0, −v_r·k_y, −v_r·k_θ]],
// so a small error must decay like exp(λ·t), λ = max Re eig(A) < 0.
struct ArcReference {
  Eigen::Vector3d start;
  double v;
  double omega;

  [[nodiscard]] ReferenceState at(double t) const {
    ReferenceState r;
    r.t = t;
    const double heading = start.z() + omega * t;
    if (std::abs(omega) > 1e-12) {
      r.x = start.x() + v / omega * (std::sin(heading) - std::sin(start.z()));
      r.y = start.y() - v / omega * (std::cos(heading) - std::cos(start.z()));
    } else {
      r.x = start.x() + v * t * std::cos(start.z());
      r.y = start.y() + v * t * std::sin(start.z());
    }
    r.heading = wrap_angle(heading);
    r.v = v;
    r.omega = omega;
    return r;
  }
};

Eigen::Vector3d unicycle_derivative(const Eigen::Vector3d& pose, const ArcReference& reference, double t,
                                    const TrackingGains& gains) {
  const VelocityCommand u = kanayama_control(reference.at(t), {pose.x(), pose.y(), pose.z()}, gains);
  return {u.v * std::cos(pose.z()), u.v * std::sin(pose.z()), u.omega};
}

Eigen::Vector3d error_vector(const Eigen::Vector3d& pose, const ReferenceState& reference) {
  const TrackingError e = tracking_error({reference.x, reference.y, reference.heading}, {pose.x(), pose.y(), pose.z()});
  return {e.along, e.cross, e.heading};
}

// The largest deviation, relative to |e0|, of the simulated error from the linearized loop's, and the
// final error relative to |e0|.
struct Comparison {
  double deviation;
  double final_ratio;
};

Comparison run_against_linearization(const ArcReference& reference, const TrackingGains& gains,
                                     const Eigen::Vector3d& e0, const Eigen::Matrix3d& a, double duration) {
  constexpr double kStep = 2e-3;  // [s] RK4 step: far below the loop's time constants (≥ 0.3 s)
  // Place the robot at the error e0 expressed in its own frame.
  const ReferenceState r0 = reference.at(0.0);
  const double theta = r0.heading - e0.z();
  Eigen::Vector3d pose(r0.x - (std::cos(theta) * e0.x() - std::sin(theta) * e0.y()),
                       r0.y - (std::sin(theta) * e0.x() + std::cos(theta) * e0.y()), theta);
  EXPECT_NEAR((error_vector(pose, r0) - e0).norm(), 0.0, 1e-9);
  Eigen::Vector3d linear = e0;
  double deviation = 0.0;
  const int steps = static_cast<int>(std::ceil(duration / kStep));
  for (int k = 0; k < steps; ++k) {
    const double t = k * kStep;
    const Eigen::Vector3d k1 = unicycle_derivative(pose, reference, t, gains);
    const Eigen::Vector3d k2 = unicycle_derivative(pose + 0.5 * kStep * k1, reference, t + 0.5 * kStep, gains);
    const Eigen::Vector3d k3 = unicycle_derivative(pose + 0.5 * kStep * k2, reference, t + 0.5 * kStep, gains);
    const Eigen::Vector3d k4 = unicycle_derivative(pose + kStep * k3, reference, t + kStep, gains);
    pose += kStep / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    const Eigen::Vector3d l1 = a * linear;
    const Eigen::Vector3d l2 = a * (linear + 0.5 * kStep * l1);
    const Eigen::Vector3d l3 = a * (linear + 0.5 * kStep * l2);
    const Eigen::Vector3d l4 = a * (linear + kStep * l3);
    linear += kStep / 6.0 * (l1 + 2.0 * l2 + 2.0 * l3 + l4);
    deviation = std::max(deviation, (error_vector(pose, reference.at((k + 1) * kStep)) - linear).norm());
  }
  return {deviation / e0.norm(), error_vector(pose, reference.at(steps * kStep)).norm() / e0.norm()};
}

TEST(KanayamaControl, SmallRandomErrorsDecayExponentiallyAsTheLinearizedLoopPredicts) {
  constexpr int kCases = 40;
  constexpr double kMaxInitialError = 0.1;  // [m, rad] per component
  // Against ė = A·e the simulated error deviates by second-order terms: a few percent of |e0| at
  // |e0| ≈ 0.1 and ten times less at a tenth of it.
  constexpr double kLinearTolerance = 0.1;
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> speed(0.5, 1.5);
  std::uniform_real_distribution<double> turn(-0.3, 0.3);
  std::uniform_real_distribution<double> error(-kMaxInitialError, kMaxInitialError);
  std::uniform_real_distribution<double> position(-50.0, 50.0);
  std::uniform_real_distribution<double> heading(-std::numbers::pi, std::numbers::pi);
  std::uniform_int_distribution<int> gain_choice(0, 2);
  const std::array<TrackingGains, 3> gain_sets{TrackingGains{}, TrackingGains{1.0, 1.0, 2.0},
                                               TrackingGains{3.0, 2.0, 3.0}};

  for (int c = 0; c < kCases; ++c) {
    const TrackingGains gains = gain_sets[static_cast<std::size_t>(gain_choice(rng))];
    const ArcReference reference{{position(rng), position(rng), heading(rng)}, speed(rng), turn(rng)};
    Eigen::Matrix3d a;
    a << -gains.k_x, reference.omega, 0.0, -reference.omega, 0.0, reference.v, 0.0, -reference.v * gains.k_y,
        -reference.v * gains.k_theta;
    const Eigen::Vector3cd eigenvalues = a.eigenvalues();
    double rate = -1e300;
    for (int i = 0; i < 3; ++i) rate = std::max(rate, eigenvalues(i).real());
    ASSERT_LT(rate, 0.0) << "case " << c;  // the linearized loop is exponentially stable
    const double duration = 10.0 / -rate;  // e^-10 ≈ 4.5e-5 of the slowest mode
    const Eigen::Vector3d e0(error(rng), error(rng), error(rng));

    const Comparison full = run_against_linearization(reference, gains, e0, a, duration);
    const Comparison tenth = run_against_linearization(reference, gains, 0.1 * e0, a, duration);
    const auto where = ::testing::Message() << "case " << c << ": v_r " << reference.v << ", ω_r " << reference.omega
                                            << ", λ " << rate << ", |e0| " << e0.norm();
    EXPECT_LT(full.final_ratio, 1e-3) << where;
    EXPECT_LT(tenth.final_ratio, 1e-3) << where;
    EXPECT_LT(full.deviation, kLinearTolerance) << where;
    // Second order: a tenth of the error, a tenth of the relative deviation (with room for roundoff).
    EXPECT_LT(tenth.deviation, 0.15 * full.deviation + 1e-9) << where;
  }
}

TEST(LimitWheelSpeeds, KeepsTheCurvatureAndTheWheelLimit) {
  constexpr double kWheelBase = 0.5;
  constexpr double kLimit = 2.5;
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> speed(-6.0, 6.0);
  std::uniform_real_distribution<double> turn(-20.0, 20.0);
  int limited = 0;
  for (int i = 0; i < 1000; ++i) {
    const VelocityCommand in{speed(rng), turn(rng)};
    const VelocityCommand out = limit_wheel_speeds(in, kWheelBase, kLimit);
    // Independent wheel speeds: v ∓ ω·l/2.
    const double in_fastest =
        std::max(std::abs(in.v - in.omega * kWheelBase / 2), std::abs(in.v + in.omega * kWheelBase / 2));
    const double out_fastest =
        std::max(std::abs(out.v - out.omega * kWheelBase / 2), std::abs(out.v + out.omega * kWheelBase / 2));
    if (in_fastest <= kLimit) {
      EXPECT_EQ(out.v, in.v);
      EXPECT_EQ(out.omega, in.omega);
      continue;
    }
    ++limited;
    // The fastest wheel is at the limit, not below it: the command is scaled no more than needed.
    EXPECT_NEAR(out_fastest, kLimit, 1e-12);
    // The same curvature and direction: (v, ω) is a positive multiple of the input.
    EXPECT_NEAR(out.v * in.omega - out.omega * in.v, 0.0, 1e-12 * in_fastest * in_fastest);
    EXPECT_GE(out.v * in.v, 0.0);
    EXPECT_GE(out.omega * in.omega, 0.0);
    EXPECT_LE(std::abs(out.v), std::abs(in.v));
  }
  EXPECT_GT(limited, 100);  // the draw exercises the limit
  // A spin in place keeps v = 0 and turns at the limit: ω = 2·limit/l.
  const VelocityCommand spin = limit_wheel_speeds({0.0, 100.0}, kWheelBase, kLimit);
  EXPECT_EQ(spin.v, 0.0);
  EXPECT_NEAR(spin.omega, 2.0 * kLimit / kWheelBase, 1e-12);
  // Zero stays zero.
  const VelocityCommand zero = limit_wheel_speeds({0.0, 0.0}, kWheelBase, kLimit);
  EXPECT_EQ(zero.v, 0.0);
  EXPECT_EQ(zero.omega, 0.0);
}

// Random robots for the law over arrays: estimates around their references, headings anywhere in (−π, π],
// with the extremes of the heading error (a robot facing away, headings on both sides of ±π).
void random_robots(std::mt19937_64& rng, std::size_t count, std::vector<ReferenceState>& references,
                   std::vector<Pose2>& estimates) {
  std::uniform_real_distribution<double> offset(-2.0, 2.0);
  std::uniform_real_distribution<double> heading(-std::numbers::pi, std::numbers::pi);
  for (std::size_t i = 0; i < count; ++i) {
    const ReferenceState r = random_reference(rng);
    references.push_back(r);
    estimates.push_back({r.x + offset(rng), r.y + offset(rng), heading(rng)});
  }
  references[0].heading = std::numbers::pi;
  estimates[0].heading = -std::nextafter(std::numbers::pi, 0.0);
  estimates[1].heading = wrap_angle(references[1].heading + std::numbers::pi);
}

std::uint64_t bits(double value) { return std::bit_cast<std::uint64_t>(value); }

// The simulator's way (kanayama_controls over the robots of a chunk) is kanayama_control robot by robot to
// the bit, on every instruction set the kernel is compiled for (whatever its vector width), for a count that
// is no multiple of any width and for any split of the arrays.
TEST(KanayamaControls, ArraysGiveTheBitsOfEachRobotOnEveryInstructionSet) {
  constexpr std::size_t kCount = 137;
  std::mt19937_64 rng(kSeed);
  std::vector<ReferenceState> references;
  std::vector<Pose2> estimates;
  random_robots(rng, kCount, references, estimates);
  const TrackingGains gains{3.0, 2.0, 2.5};
  std::vector<VelocityCommand> expected;
  for (std::size_t i = 0; i < kCount; ++i) expected.push_back(kanayama_control(references[i], estimates[i], gains));
  const std::vector<int64_t> targets = hwy::SupportedAndGeneratedTargets();
  ASSERT_GE(targets.size(), 2U) << "one instruction set only: nothing to compare";
  for (const int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    std::vector<VelocityCommand> all(kCount), split(kCount);
    kanayama_controls(references, estimates, gains, all);
    constexpr std::size_t kSplit = 50;
    kanayama_controls(std::span(references).first(kSplit), std::span(estimates).first(kSplit), gains,
                      std::span(split).first(kSplit));
    kanayama_controls(std::span(references).subspan(kSplit), std::span(estimates).subspan(kSplit), gains,
                      std::span(split).subspan(kSplit));
    for (std::size_t i = 0; i < kCount; ++i) {
      const VelocityCommand one = kanayama_control(references[i], estimates[i], gains);
      for (const VelocityCommand& command : {all[i], split[i], one}) {
        ASSERT_EQ(bits(command.v), bits(expected[i].v)) << hwy::TargetName(target) << ", robot " << i;
        ASSERT_EQ(bits(command.omega), bits(expected[i].omega)) << hwy::TargetName(target) << ", robot " << i;
      }
    }
  }
  hwy::SetSupportedTargetsForTest(0);
}

// Against the law written with libm's sine and cosine: the kernels' are within an ulp of them, so the
// commands agree to rounding (errors up to a few metres, speeds of order 1).
TEST(KanayamaControls, AgreeWithTheLawInLibmsSineAndCosine) {
  constexpr std::size_t kCount = 2000;
  std::mt19937_64 rng(kSeed + 1);
  std::vector<ReferenceState> references;
  std::vector<Pose2> estimates;
  random_robots(rng, kCount, references, estimates);
  const TrackingGains gains;
  std::vector<VelocityCommand> commands(kCount);
  kanayama_controls(references, estimates, gains, commands);
  for (std::size_t i = 0; i < kCount; ++i) {
    const ReferenceState& r = references[i];
    const Pose2& p = estimates[i];
    const double c = std::cos(p.heading);
    const double s = std::sin(p.heading);
    const double along = c * (r.x - p.x) + s * (r.y - p.y);
    const double cross = -s * (r.x - p.x) + c * (r.y - p.y);
    const double heading = std::remainder(r.heading - p.heading, 2.0 * std::numbers::pi);
    EXPECT_NEAR(commands[i].v, r.v * std::cos(heading) + gains.k_x * along, 1e-13) << i;
    EXPECT_NEAR(commands[i].omega, r.omega + r.v * (gains.k_y * cross + gains.k_theta * std::sin(heading)), 1e-13)
        << i;
  }
}

TEST(KanayamaControls, RefusesArraysOfDifferentSizes) {
  std::vector<ReferenceState> references(3);
  std::vector<Pose2> estimates(2);
  std::vector<VelocityCommand> out(3);
  std::string message;
  try {
    kanayama_controls(references, estimates, TrackingGains{}, out);
  } catch (const std::invalid_argument& e) {
    message = e.what();
  }
  EXPECT_EQ(message, "kanayama_controls: arrays of one size");
}

}  // namespace
}  // namespace formation
