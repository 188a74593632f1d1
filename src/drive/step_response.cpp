#include "formation/drive/step_response.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include "formation/core/validation.hpp"

namespace formation {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRiseLow = 0.1;
constexpr double kRiseHigh = 0.9;
constexpr double kSettlingBand = 0.02;
constexpr double kSteadyStateWindow = 0.1;

void validate_series(std::span<const double> t, std::span<const double> y, double target) {
  if (t.size() != y.size()) {
    throw ParameterError("step_metrics.y", std::to_string(y.size()) + " samples must match the " +
                                               std::to_string(t.size()) + " samples of step_metrics.t");
  }
  if (t.size() < 2) {
    throw ParameterError("step_metrics.t", std::to_string(t.size()) + " samples must be at least 2");
  }
  require_finite("step_metrics.target", target);
  // Keys are only formatted for the sample that fails, so that the check stays cheap on long series.
  const auto key = [](const char* series, std::size_t k) {
    return std::string("step_metrics.") + series + "[" + std::to_string(k) + "]";
  };
  for (std::size_t k = 0; k < t.size(); ++k) {
    if (!std::isfinite(t[k])) require_finite(key("t", k), t[k]);
    if (!std::isfinite(y[k])) require_finite(key("y", k), y[k]);
    if (k > 0 && !(t[k] > t[k - 1])) {
      throw ParameterError(key("t", k), format_value(t[k]) + " must be greater than the previous sample (" +
                                            format_value(t[k - 1]) + ")");
    }
  }
}

/// First time the normalised progress (y − y₀)/Δ reaches `level`, interpolated between samples.
std::optional<double> first_crossing(std::span<const double> t, std::span<const double> y, double delta, double level) {
  double previous = 0.0;
  for (std::size_t k = 1; k < t.size(); ++k) {
    const double progress = (y[k] - y.front()) / delta;
    if (progress >= level) {
      const double fraction = (level - previous) / (progress - previous);
      return t[k - 1] + fraction * (t[k] - t[k - 1]);
    }
    previous = progress;
  }
  return std::nullopt;
}

/// Time after which |y − target| stays within `band`; nullopt if the last sample is outside.
std::optional<double> settling_instant(std::span<const double> t, std::span<const double> y, double target,
                                       double band) {
  std::size_t k = y.size();
  while (k > 0 && std::abs(y[k - 1] - target) <= band) --k;
  if (k == 0) return t.front();
  if (k == y.size()) return std::nullopt;
  const double outside = std::abs(y[k - 1] - target) - band;
  const double inside = std::abs(y[k] - target) - band;
  return t[k - 1] + outside / (outside - inside) * (t[k] - t[k - 1]);
}

}  // namespace

StepMetrics compute_step_metrics(std::span<const double> t, std::span<const double> y, double target) {
  validate_series(t, y, target);
  StepMetrics metrics;
  metrics.final_value = y.back();

  const double window_start = t.back() - kSteadyStateWindow * (t.back() - t.front());
  double error_sum = 0.0;
  std::size_t count = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    if (t[k] < window_start) continue;
    error_sum += std::abs(target - y[k]);
    ++count;
  }
  metrics.steady_state_error = error_sum / static_cast<double>(count);

  const double delta = target - y.front();
  if (delta == 0.0) {
    metrics.rise_time_s = metrics.overshoot_percent = metrics.settling_time_s = kNaN;
    return metrics;
  }

  const std::optional<double> low = first_crossing(t, y, delta, kRiseLow);
  const std::optional<double> high = first_crossing(t, y, delta, kRiseHigh);
  metrics.rose = high.has_value();
  metrics.rise_time_s = metrics.rose ? *high - *low : kNaN;

  double peak = 0.0;
  for (const double value : y) peak = std::max(peak, (value - y.front()) / delta);
  metrics.overshoot_percent = 100.0 * std::max(0.0, peak - 1.0);

  const std::optional<double> settled = settling_instant(t, y, target, kSettlingBand * std::abs(delta));
  metrics.settled = settled.has_value();
  metrics.settling_time_s = metrics.settled ? *settled - t.front() : kNaN;
  return metrics;
}

StepResponse simulate_step_response(const DriveParams& simulated, const WheelDriverParams& driver, StepKind kind,
                                    double magnitude, double dt, double duration) {
  simulated.validate("drive");
  driver.nominal.validate("nominal_motor");
  require_positive("nominal_motor.body_mass", driver.body_mass);
  driver.gains.validate("wheel_pid");
  require_finite("step.magnitude", magnitude);
  if (magnitude == 0.0) throw ParameterError("step.magnitude", "0 must be non-zero");
  require_positive("step.dt", dt);
  require_less("step.dt", dt, "step.duration", duration);

  // The last step is shortened so that the last sample falls on `duration` (docs/design.md, "Conventions").
  const auto steps = static_cast<std::size_t>(std::ceil(duration / dt - 1e-9));
  const double last_dt = duration - static_cast<double>(steps - 1) * dt;
  const DifferentialDrive drive(simulated, dt);
  const DifferentialDrive last_drive(simulated, last_dt);

  StepResponse response;
  response.kind = kind;
  response.target = magnitude;
  const double v_ref = kind == StepKind::linear ? magnitude : 0.0;
  const double w_ref = kind == StepKind::angular ? magnitude : 0.0;
  const WheelSpeeds setpoint = wheel_speeds(v_ref, w_ref, simulated.wheel_base);

  for (std::vector<double>* series : {&response.time, &response.linear_velocity, &response.angular_velocity,
                                      &response.left_voltage, &response.right_voltage}) {
    series->reserve(steps + 1);
  }

  DriveState state;
  WheelDriverState driver_state;
  for (std::size_t k = 0; k <= steps; ++k) {
    const bool last_step = k + 1 == steps;
    const double h = last_step ? last_dt : dt;
    const Eigen::Vector2d voltage =
        wheel_driver_step(driver, driver_state, setpoint, drive.wheel_linear_speeds(state), h);

    response.time.push_back(k == steps ? duration : static_cast<double>(k) * dt);
    response.linear_velocity.push_back(drive.linear_velocity(state));
    response.angular_velocity.push_back(drive.angular_velocity(state));
    response.left_voltage.push_back(voltage.x());
    response.right_voltage.push_back(voltage.y());
    if (k < steps) state = (last_step ? last_drive : drive).advance(state, voltage);
  }

  const bool linear = kind == StepKind::linear;
  response.metrics =
      compute_step_metrics(response.time, linear ? response.linear_velocity : response.angular_velocity, magnitude);
  response.cross_axis_steady_state_error =
      compute_step_metrics(response.time, linear ? response.angular_velocity : response.linear_velocity, 0.0)
          .steady_state_error;
  return response;
}

}  // namespace formation
