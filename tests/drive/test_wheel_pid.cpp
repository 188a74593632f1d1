// The wheel PID law term by term, its limits, anti-windup on a first-order plant, and validation.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>

#include "formation/core/validation.hpp"
#include "formation/drive/wheel_pid.hpp"
#include "support/expect_parameter_error.hpp"

namespace formation {
namespace {

void expect_gain_error(const WheelPidGains& gains, const std::string& field, const std::string& value,
                       const std::string& limit) {
  test_support::expect_parameter_error([&] { gains.validate("wheel_pid"); }, field, value, limit);
}

constexpr std::uint64_t kSeed = 1190376;
constexpr int kRandomCases = 200;
constexpr double kTolerance = 1e-12;
constexpr double kNoLimit = std::numeric_limits<double>::infinity();

WheelPidGains only(double kp, double ki, double kd) {
  WheelPidGains gains;
  gains.kp = kp;
  gains.ki = ki;
  gains.kd = kd;
  gains.setpoint_weight = 1.0;
  gains.antiwindup_gain = 0.0;
  return gains;
}

TEST(PidStep, PureProportionalIsGainTimesErrorPlusFeedforward) {
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> value(-5.0, 5.0);
  for (int c = 0; c < kRandomCases; ++c) {
    const double kp = std::abs(value(rng)) * 10.0;
    const double setpoint = value(rng);
    const double measurement = value(rng);
    const double feedforward = value(rng);
    PidState state;
    const PidOutput out = pid_step(only(kp, 0.0, 0.0), state, setpoint, measurement, feedforward, 0.01, kNoLimit);
    EXPECT_TRUE(out.valid);
    EXPECT_FALSE(out.saturated);
    EXPECT_NEAR(out.voltage, kp * (setpoint - measurement) + feedforward, kTolerance * (1.0 + std::abs(out.voltage)));
  }
}

TEST(PidStep, SetpointWeightScalesOnlyTheSetpointInTheProportionalTerm) {
  WheelPidGains gains = only(20.0, 0.0, 0.0);
  gains.setpoint_weight = 0.6;
  PidState state;
  const PidOutput out = pid_step(gains, state, 1.5, 0.4, 2.0, 0.01, kNoLimit);
  EXPECT_NEAR(out.voltage, 20.0 * (0.6 * 1.5 - 0.4) + 2.0, kTolerance);
}

TEST(PidStep, IntegralAccumulatesKiTimesErrorTimesDt) {
  std::mt19937_64 rng(kSeed + 1);
  std::uniform_real_distribution<double> value(-2.0, 2.0);
  for (int c = 0; c < 20; ++c) {
    const double ki = 50.0 * std::abs(value(rng));
    const double dt = 0.001 + 0.01 * std::abs(value(rng));
    PidState state;
    double expected = 0.0;
    for (int k = 0; k < 100; ++k) {
      const double setpoint = value(rng);
      const double measurement = value(rng);
      expected += ki * (setpoint - measurement) * dt;
      const PidOutput out = pid_step(only(0.0, ki, 0.0), state, setpoint, measurement, 0.0, dt, kNoLimit);
      ASSERT_NEAR(state.integral, expected, 1e-10);
      ASSERT_NEAR(out.voltage, expected, 1e-10);
    }
  }
}

TEST(PidStep, DerivativeOnMeasurementIgnoresSetpointStepsButReactsToTheMeasurement) {
  const double kd = 0.8;
  const double tf = 0.02;
  const double dt = 0.01;
  WheelPidGains gains = only(0.0, 0.0, kd);
  gains.derivative_filter_time = tf;
  PidState state;
  for (const double setpoint : {0.0, 1.0, -3.0, 2.0}) {
    EXPECT_NEAR(pid_step(gains, state, setpoint, 0.5, 1.25, dt, kNoLimit).voltage, 1.25, kTolerance);
  }
  // A measurement jump Δ through the backward-Euler filter: ẏ_f = Δ/(Tf + dt), then ·Tf/(Tf + dt) each step.
  const double jump = 0.3;
  double expected_rate = jump / (tf + dt);
  EXPECT_NEAR(pid_step(gains, state, 2.0, 0.5 + jump, 1.25, dt, kNoLimit).voltage, 1.25 - kd * expected_rate,
              kTolerance);
  for (int k = 0; k < 5; ++k) {
    expected_rate *= tf / (tf + dt);
    EXPECT_NEAR(pid_step(gains, state, 2.0, 0.5 + jump, 1.25, dt, kNoLimit).voltage, 1.25 - kd * expected_rate,
                kTolerance);
  }
}

TEST(PidStep, FilteredDerivativeOfARampConvergesToTheSlope) {
  WheelPidGains gains = only(0.0, 0.0, 2.0);
  gains.derivative_filter_time = 0.05;
  PidState state;
  const double slope = 0.7;
  const double dt = 0.01;
  PidOutput out;
  for (int k = 0; k < 500; ++k) out = pid_step(gains, state, 0.0, slope * k * dt, 0.0, dt, kNoLimit);
  EXPECT_NEAR(out.voltage, -2.0 * slope, 1e-9);
}

TEST(PidStep, OutputNeverExceedsTheLimitAndTheFlagSaysWhenItClamped) {
  std::mt19937_64 rng(kSeed + 2);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int c = 0; c < kRandomCases; ++c) {
    WheelPidGains gains;
    gains.kp = 200.0 * unit(rng);
    gains.ki = 1000.0 * unit(rng);
    gains.kd = 5.0 * unit(rng);
    gains.derivative_filter_time = 0.05 * unit(rng);
    gains.antiwindup_gain = 50.0 * unit(rng);
    gains.setpoint_weight = unit(rng);
    const double limit = 1.0 + 30.0 * unit(rng);
    PidState state;
    for (int k = 0; k < 50; ++k) {
      const PidOutput out = pid_step(gains, state, 4.0 * (unit(rng) - 0.5), 4.0 * (unit(rng) - 0.5),
                                     20.0 * (unit(rng) - 0.5), 0.001 + 0.05 * unit(rng), limit);
      ASSERT_LE(std::abs(out.voltage), limit);
      ASSERT_EQ(out.saturated, std::abs(out.unsaturated_voltage) > limit);
      if (!out.saturated) {
        ASSERT_EQ(out.voltage, out.unsaturated_voltage);
      }
    }
  }
}

/// Closed loop on an exact discretisation of y' = (K·u − y)/τ whose wheel is stalled (y held at 0)
/// for the first `kStall` steps, so the output sits on the rail; returns the overshoot after release
/// and the largest |integral|.
struct WindupRun {
  double overshoot{0.0};
  double max_integral{0.0};
};

WindupRun run_windup(double antiwindup_gain) {
  constexpr double kGain = 0.18;  // m/s per V
  constexpr double kTau = 0.4;    // s
  constexpr double kDt = 0.01;
  constexpr double kLimit = 24.0;
  constexpr int kStall = 1000;
  constexpr double kSetpoint = 2.0;  // needs 11 V of the 24 V rail
  WheelPidGains gains = only(40.0, 100.0, 0.0);
  gains.antiwindup_gain = antiwindup_gain;
  const double decay = std::exp(-kDt / kTau);
  PidState state;
  double y = 0.0;
  WindupRun run;
  for (int k = 0; k < kStall + 1500; ++k) {
    const PidOutput out = pid_step(gains, state, kSetpoint, y, 0.0, kDt, kLimit);
    if (k >= kStall) y = decay * y + (1.0 - decay) * kGain * out.voltage;
    run.max_integral = std::max(run.max_integral, std::abs(state.integral));
    run.overshoot = std::max(run.overshoot, y - kSetpoint);
  }
  return run;
}

TEST(PidStep, BackCalculationBoundsTheIntegratorAndTheRecoveryOvershoot) {
  const WindupRun with = run_windup(5.0);
  const WindupRun without = run_windup(0.0);
  // On the rail back-calculation settles where ki·e = k_b·(u_unsat − u), so
  // |I| ≤ limit + (kp + ki/k_b)·|e| with |e| = 2 m/s while stalled.
  EXPECT_LE(with.max_integral, 24.0 + (40.0 + 100.0 / 5.0) * 2.0);
  EXPECT_GT(without.max_integral, 1000.0);  // ki·e·t = 100·2·10 V, unbounded in the stall time
  EXPECT_LT(with.overshoot, 0.1);
  EXPECT_GT(without.overshoot, 10.0 * with.overshoot);
}

TEST(PidStep, InvalidInputsGiveZeroVoltsAndLeaveTheStateAlone) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const WheelPidGains gains;
  PidState state;
  (void)pid_step(gains, state, 1.0, 0.2, 3.0, 0.01, 24.0);
  const PidState before = state;
  const double bad[][5] = {{nan, 0.0, 0.0, 0.01, 24.0}, {0.0, nan, 0.0, 0.01, 24.0},  {0.0, 0.0, kNoLimit, 0.01, 24.0},
                           {0.0, 0.0, 0.0, 0.0, 24.0},  {0.0, 0.0, 0.0, -0.01, 24.0}, {0.0, 0.0, 0.0, nan, 24.0},
                           {0.0, 0.0, 0.0, 0.01, 0.0},  {0.0, 0.0, 0.0, 0.01, nan}};
  for (const auto& in : bad) {
    for (const WheelControlMode mode : {WheelControlMode::pid, WheelControlMode::feedforward_only}) {
      const PidOutput out = wheel_control_step(mode, gains, state, in[0], in[1], in[2], in[3], in[4]);
      EXPECT_FALSE(out.valid);
      EXPECT_EQ(out.voltage, 0.0);
      EXPECT_EQ(state.integral, before.integral);
      EXPECT_EQ(state.previous_measurement, before.previous_measurement);
      EXPECT_EQ(state.filtered_derivative, before.filtered_derivative);
    }
  }
}

TEST(WheelControl, FeedforwardOnlyModeClampsTheFeedforwardAndKeepsNoState) {
  const WheelPidGains gains;
  PidState state;
  const PidOutput held =
      wheel_control_step(WheelControlMode::feedforward_only, gains, state, 1.0, 0.0, 5.5, 0.01, 24.0);
  EXPECT_EQ(held.voltage, 5.5);
  EXPECT_FALSE(held.saturated);
  const PidOutput clamped =
      wheel_control_step(WheelControlMode::feedforward_only, gains, state, 1.0, 0.0, -30.0, 0.01, 24.0);
  EXPECT_EQ(clamped.voltage, -24.0);
  EXPECT_TRUE(clamped.saturated);
  EXPECT_FALSE(state.primed);
  EXPECT_EQ(state.integral, 0.0);

  PidState pid_state;
  PidState reference;
  EXPECT_EQ(wheel_control_step(WheelControlMode::pid, gains, pid_state, 1.0, 0.2, 3.0, 0.01, 24.0).voltage,
            pid_step(gains, reference, 1.0, 0.2, 3.0, 0.01, 24.0).voltage);
  EXPECT_EQ(to_string(WheelControlMode::pid), "pid");
  EXPECT_EQ(to_string(WheelControlMode::feedforward_only), "feedforward_only");
}

TEST(WheelPidValidation, EveryGainMustBeNonNegativeAndTheWeightWithinZeroOne) {
  const std::pair<const char*, double WheelPidGains::*> fields[] = {
      {"kp", &WheelPidGains::kp},
      {"ki", &WheelPidGains::ki},
      {"kd", &WheelPidGains::kd},
      {"derivative_filter_time", &WheelPidGains::derivative_filter_time},
      {"antiwindup_gain", &WheelPidGains::antiwindup_gain},
  };
  for (const auto& [name, member] : fields) {
    WheelPidGains gains;
    gains.*member = -0.5;
    expect_gain_error(gains, std::string("wheel_pid.") + name, "-0.5", "at least 0");
    gains.*member = std::numeric_limits<double>::infinity();
    expect_gain_error(gains, std::string("wheel_pid.") + name, "inf", "not a finite number");
  }
  WheelPidGains gains;
  gains.setpoint_weight = 1.5;
  expect_gain_error(gains, "wheel_pid.setpoint_weight", "1.5", "within [0, 1]");
  gains.setpoint_weight = -0.1;
  expect_gain_error(gains, "wheel_pid.setpoint_weight", "-0.1", "within [0, 1]");
  EXPECT_NO_THROW(WheelPidGains{}.validate("wheel_pid"));
}

}  // namespace
}  // namespace formation
