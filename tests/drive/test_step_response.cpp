// Step metrics against closed-form first- and second-order responses, the degenerate cases, and the
// paper's section 3.4 claim: with the default gains on the mismatched motors, the PID removes the
// steady-state error that the feedforward alone leaves.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"
#include "formation/drive/step_response.hpp"
#include "support/expect_parameter_error.hpp"

namespace formation {
namespace {

using test_support::expect_parameter_error;

constexpr std::uint64_t kSeed = 119376;
constexpr int kRandomCases = 20;
constexpr int kSamples = 20001;
constexpr double kMetricTolerance = 1e-3;            // relative; worst seen 2.5e-4 (sample mean vs. integral)
constexpr double kPaperLinearError = 0.03;           // m/s, paper section 3.4
const double kPaperAngularError = deg_to_rad(0.01);  // rad/s, paper section 3.4

struct Series {
  std::vector<double> t;
  std::vector<double> y;
};

Series sample(const std::function<double(double)>& f, double duration) {
  Series s;
  for (int k = 0; k < kSamples; ++k) {
    s.t.push_back(duration * k / (kSamples - 1));
    s.y.push_back(f(s.t.back()));
  }
  return s;
}

/// Bisection for f(t) = level on [a, b] with f(a) < level < f(b) or the reverse.
double solve(const std::function<double(double)>& f, double level, double a, double b) {
  const bool rising = f(a) < level;
  for (int k = 0; k < 200; ++k) {
    const double m = 0.5 * (a + b);
    ((f(m) < level) == rising ? a : b) = m;
  }
  return 0.5 * (a + b);
}

TEST(StepMetrics, FirstOrderResponseMatchesClosedForms) {
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int c = 0; c < kRandomCases; ++c) {
    const double tau = 0.05 + unit(rng);
    const double start = 4.0 * (unit(rng) - 0.5);
    const double target = start + (unit(rng) < 0.5 ? -1.0 : 1.0) * (0.1 + 3.0 * unit(rng));
    const double delta = target - start;
    const double duration = 10.0 * tau;
    const Series s = sample([&](double t) { return start + delta * (1.0 - std::exp(-t / tau)); }, duration);
    const StepMetrics m = compute_step_metrics(s.t, s.y, target);
    EXPECT_TRUE(m.rose);
    EXPECT_TRUE(m.settled);
    EXPECT_NEAR(m.rise_time_s, std::log(9.0) * tau, kMetricTolerance * tau);  // 2.197·τ
    EXPECT_NEAR(m.settling_time_s, std::log(50.0) * tau, kMetricTolerance * tau);
    EXPECT_EQ(m.overshoot_percent, 0.0);
    // Mean of |Δ|·e^(−t/τ) over the last 10 % of the window.
    const double a = 0.9 * duration;
    const double expected_error =
        std::abs(delta) * tau * (std::exp(-a / tau) - std::exp(-duration / tau)) / (duration - a);
    EXPECT_NEAR(m.steady_state_error, expected_error, kMetricTolerance * expected_error);
    EXPECT_EQ(m.final_value, s.y.back());
  }
}

TEST(StepMetrics, UnderdampedSecondOrderResponseMatchesClosedForms) {
  std::mt19937_64 rng(kSeed + 1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int c = 0; c < kRandomCases; ++c) {
    const double zeta = 0.1 + 0.8 * unit(rng);
    const double wn = 1.0 + 20.0 * unit(rng);
    const double root = std::sqrt(1.0 - zeta * zeta);
    const double wd = wn * root;
    const auto y = [&](double t) {
      return 1.0 - std::exp(-zeta * wn * t) * (std::cos(wd * t) + zeta / root * std::sin(wd * t));
    };
    const double duration = 12.0 / (zeta * wn);
    const Series s = sample(y, duration);
    const StepMetrics m = compute_step_metrics(s.t, s.y, 1.0);

    const double peak_time = std::numbers::pi / wd;  // y rises monotonically up to here
    const double rise = solve(y, 0.9, 0.0, peak_time) - solve(y, 0.1, 0.0, peak_time);
    EXPECT_NEAR(m.rise_time_s, rise, kMetricTolerance * rise);
    const double overshoot = 100.0 * std::exp(-zeta * std::numbers::pi / root);
    EXPECT_NEAR(m.overshoot_percent, overshoot, kMetricTolerance * overshoot);

    // |y − 1| peaks at e^(−ζ·ωn·t_k) at t_k = kπ/ωd; the last peak above 2 % brackets the settling instant.
    const int last_peak = static_cast<int>(std::floor(std::log(50.0) / (zeta * wn * peak_time)));
    const auto distance = [&](double t) { return std::abs(y(t) - 1.0); };
    const double settling = solve(distance, 0.02, last_peak * peak_time, (last_peak + 1) * peak_time);
    EXPECT_TRUE(m.settled);
    EXPECT_NEAR(m.settling_time_s, settling, kMetricTolerance * settling) << "zeta " << zeta;
  }
}

TEST(StepMetrics, ResponsesThatNeverRiseOrNeverSettleAreFlaggedWithNaN) {
  const Series flat = sample([](double) { return 0.0; }, 1.0);
  const StepMetrics never_rose = compute_step_metrics(flat.t, flat.y, 1.0);
  EXPECT_FALSE(never_rose.rose);
  EXPECT_TRUE(std::isnan(never_rose.rise_time_s));
  EXPECT_FALSE(never_rose.settled);
  EXPECT_TRUE(std::isnan(never_rose.settling_time_s));
  EXPECT_EQ(never_rose.overshoot_percent, 0.0);
  EXPECT_DOUBLE_EQ(never_rose.steady_state_error, 1.0);

  const Series halfway = sample([](double t) { return 0.5 * (1.0 - std::exp(-t)); }, 10.0);
  EXPECT_FALSE(compute_step_metrics(halfway.t, halfway.y, 1.0).rose);

  const Series ringing = sample([](double t) { return 1.0 - std::cos(10.0 * t); }, 5.0);
  const StepMetrics never_settled = compute_step_metrics(ringing.t, ringing.y, 1.0);
  EXPECT_TRUE(never_settled.rose);
  EXPECT_FALSE(never_settled.settled);
  EXPECT_TRUE(std::isnan(never_settled.settling_time_s));
  EXPECT_NEAR(never_settled.overshoot_percent, 100.0, 1e-3);

  const Series no_step = sample([](double t) { return 0.1 * std::sin(t); }, 1.0);
  const StepMetrics zero = compute_step_metrics(no_step.t, no_step.y, 0.0);
  EXPECT_TRUE(std::isnan(zero.rise_time_s));
  EXPECT_TRUE(std::isnan(zero.overshoot_percent));
  EXPECT_TRUE(std::isnan(zero.settling_time_s));
  EXPECT_FALSE(zero.rose);
  EXPECT_FALSE(zero.settled);
  EXPECT_GT(zero.steady_state_error, 0.0);
}

TEST(StepMetrics, MalformedSeriesAreRejectedWithTheFieldAndTheValue) {
  const std::vector<double> t{0.0, 0.1, 0.2};
  const std::vector<double> y{0.0, 0.5, 0.9};
  const std::vector<double> short_y{0.0, 0.5};
  expect_parameter_error([&] { (void)compute_step_metrics(t, short_y, 1.0); }, "step_metrics.y", "2 samples",
                         "3 samples of step_metrics.t");
  const std::vector<double> one{0.0};
  expect_parameter_error([&] { (void)compute_step_metrics(one, one, 1.0); }, "step_metrics.t", "1 samples",
                         "at least 2");
  const std::vector<double> backwards{0.0, 0.2, 0.1};
  expect_parameter_error([&] { (void)compute_step_metrics(backwards, y, 1.0); }, "step_metrics.t[2]", "0.1",
                         "greater than the previous sample (0.2)");
  const std::vector<double> with_nan{0.0, std::numeric_limits<double>::quiet_NaN(), 0.9};
  expect_parameter_error([&] { (void)compute_step_metrics(t, with_nan, 1.0); }, "step_metrics.y[1]", "nan",
                         "not a finite number");
  expect_parameter_error([&] { (void)compute_step_metrics(t, y, std::numeric_limits<double>::infinity()); },
                         "step_metrics.target", "inf", "not a finite number");
}

struct DefaultRuns {
  StepResponse pid_linear;
  StepResponse pid_angular;
  StepResponse open_linear;
  StepResponse open_angular;
};

const DefaultRuns& default_runs() {
  static const DefaultRuns runs = [] {
    const DriveParams drive = default_simulated_drive();
    const MotorParams nominal;
    const WheelPidGains gains;
    const auto run = [&](WheelControlMode mode, StepKind kind, double magnitude) {
      return simulate_step_response(drive, {nominal, drive.body_mass, gains, mode}, kind, magnitude, 0.01, 5.0);
    };
    return DefaultRuns{run(WheelControlMode::pid, StepKind::linear, 1.0),
                       run(WheelControlMode::pid, StepKind::angular, 0.5),
                       run(WheelControlMode::feedforward_only, StepKind::linear, 1.0),
                       run(WheelControlMode::feedforward_only, StepKind::angular, 0.5)};
  }();
  return runs;
}

TEST(StepResponse, DefaultGainsBeatThePapersSteadyStateErrorsOnTheMismatchedMotors) {
  const DefaultRuns& runs = default_runs();
  // "Far below": at least an order of magnitude under the paper's numbers.
  EXPECT_LT(runs.pid_linear.metrics.steady_state_error, 0.01 * kPaperLinearError);
  EXPECT_LT(runs.pid_linear.cross_axis_steady_state_error, 0.1 * kPaperAngularError);
  EXPECT_LT(runs.pid_angular.metrics.steady_state_error, 0.1 * kPaperAngularError);
  EXPECT_LT(runs.pid_angular.cross_axis_steady_state_error, 0.01 * kPaperLinearError);
  for (const StepResponse* r : {&runs.pid_linear, &runs.pid_angular}) {
    EXPECT_TRUE(r->metrics.settled);
    EXPECT_LT(r->metrics.overshoot_percent, 2.0);
    EXPECT_LT(r->metrics.settling_time_s, 0.5);
  }
}

TEST(StepResponse, WithoutPidTheMismatchLeavesAVisibleError) {
  const DefaultRuns& runs = default_runs();
  EXPECT_GT(runs.open_linear.metrics.steady_state_error, 100.0 * runs.pid_linear.metrics.steady_state_error);
  EXPECT_GT(runs.open_linear.metrics.steady_state_error, 0.01);    // m/s
  EXPECT_GT(runs.open_linear.cross_axis_steady_state_error, 0.1);  // rad/s: the robot turns instead
  EXPECT_GT(runs.open_angular.metrics.steady_state_error, 100.0 * runs.pid_angular.metrics.steady_state_error);
  EXPECT_GT(runs.open_angular.metrics.steady_state_error, kPaperAngularError);
  EXPECT_FALSE(runs.open_linear.metrics.settled);
}

TEST(StepResponse, FeedforwardOnlyEndsAtTheMismatchedMotorsClosedFormSteadyState) {
  const DriveParams drive = default_simulated_drive();
  const MotorParams nominal;
  for (const StepKind kind : {StepKind::linear, StepKind::angular}) {
    const double magnitude = kind == StepKind::linear ? 0.8 : -0.6;
    const StepResponse r =
        simulate_step_response(drive, {nominal, drive.body_mass, WheelPidGains{}, WheelControlMode::feedforward_only},
                               kind, magnitude, 0.01, 8.0);
    const double v = kind == StepKind::linear ? magnitude : 0.0;
    const double w = kind == StepKind::angular ? magnitude : 0.0;
    const double setpoint[2] = {v - w * drive.wheel_base / 2.0, v + w * drive.wheel_base / 2.0};
    const MotorParams* motor[2] = {&drive.left, &drive.right};
    double speed[2];
    for (int j = 0; j < 2; ++j) {
      const double nominal_rate = setpoint[j] / nominal.wheel_radius;
      const double voltage = nominal.resistance * nominal.viscous_friction * nominal_rate / nominal.torque_constant +
                             nominal.backemf_constant * nominal_rate;
      const MotorParams& m = *motor[j];
      speed[j] = m.wheel_radius * m.torque_constant * voltage /
                 (m.resistance * m.viscous_friction + m.torque_constant * m.backemf_constant);
    }
    EXPECT_NEAR(r.linear_velocity.back(), 0.5 * (speed[0] + speed[1]), 1e-6);
    EXPECT_NEAR(r.angular_velocity.back(), (speed[1] - speed[0]) / drive.wheel_base, 1e-6);
  }
}

TEST(StepResponse, SamplesEndAtTheDurationExactly) {
  const DriveParams drive = default_simulated_drive();
  const WheelDriverParams driver{MotorParams{}, drive.body_mass, WheelPidGains{}, WheelControlMode::pid};
  const StepResponse exact = simulate_step_response(drive, driver, StepKind::linear, 1.0, 0.01, 0.25);
  EXPECT_EQ(exact.time.size(), 26U);
  EXPECT_EQ(exact.time.back(), 0.25);
  const StepResponse ragged = simulate_step_response(drive, driver, StepKind::linear, 1.0, 0.01, 0.255);
  ASSERT_EQ(ragged.time.size(), 27U);
  EXPECT_EQ(ragged.time.back(), 0.255);
  EXPECT_NEAR(ragged.time[25], 0.25, 1e-12);
  for (const auto* series :
       {&ragged.linear_velocity, &ragged.angular_velocity, &ragged.left_voltage, &ragged.right_voltage}) {
    EXPECT_EQ(series->size(), ragged.time.size());
  }
  // The shortened last step lies between its neighbours on the rising response.
  EXPECT_GT(ragged.linear_velocity[26], ragged.linear_velocity[25]);
  const StepResponse longer = simulate_step_response(drive, driver, StepKind::linear, 1.0, 0.01, 0.26);
  EXPECT_LT(ragged.linear_velocity[26], longer.linear_velocity[26]);
}

TEST(StepResponse, InvalidInputsNameTheirKey) {
  const DriveParams drive = default_simulated_drive();
  const MotorParams nominal;
  const WheelPidGains gains;
  const auto run = [](const DriveParams& d, const MotorParams& n, const WheelPidGains& g, double magnitude, double dt,
                      double duration, double body_mass = 12.0) {
    (void)simulate_step_response(d, {n, body_mass, g, WheelControlMode::pid}, StepKind::linear, magnitude, dt,
                                 duration);
  };
  DriveParams bad_drive = drive;
  bad_drive.left.resistance = -1.0;
  expect_parameter_error([&] { run(bad_drive, nominal, gains, 1.0, 0.01, 1.0); }, "drive.left.resistance", "-1",
                         "greater than 0");
  MotorParams bad_nominal;
  bad_nominal.max_voltage = 0.0;
  expect_parameter_error([&] { run(drive, bad_nominal, gains, 1.0, 0.01, 1.0); }, "nominal_motor.max_voltage", "0",
                         "greater than 0");
  WheelPidGains bad_gains;
  bad_gains.ki = -2.0;
  expect_parameter_error([&] { run(drive, nominal, bad_gains, 1.0, 0.01, 1.0); }, "wheel_pid.ki", "-2", "at least 0");
  expect_parameter_error([&] { run(drive, nominal, gains, 1.0, 0.01, 1.0, 0.0); }, "nominal_motor.body_mass", "0",
                         "greater than 0");
  expect_parameter_error([&] { run(drive, nominal, gains, 0.0, 0.01, 1.0); }, "step.magnitude", "0", "non-zero");
  expect_parameter_error([&] { run(drive, nominal, gains, std::numeric_limits<double>::quiet_NaN(), 0.01, 1.0); },
                         "step.magnitude", "nan", "not a finite number");
  expect_parameter_error([&] { run(drive, nominal, gains, 1.0, -0.01, 1.0); }, "step.dt", "-0.01", "greater than 0");
  expect_parameter_error([&] { run(drive, nominal, gains, 1.0, 0.01, 0.005); }, "step.dt", "0.01",
                         "less than step.duration (0.005)");
}

}  // namespace
}  // namespace formation
