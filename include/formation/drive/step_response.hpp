#pragma once
// Step responses of the robot's linear and angular velocity with and without the wheel PID (paper
// section 3.4, Fig. 12–15), and the usual step metrics to compare them.

#include <span>
#include <vector>

#include "formation/drive/motor.hpp"
#include "formation/drive/wheel_driver.hpp"

namespace formation {

/// Metrics of a step from y(t₀) = y.front() to `target`; Δ = target − y.front().
/// A metric that does not exist is NaN, and the flags say why:
/// - rise_time_s is NaN when the response never reaches 90 % of Δ (`rose` false);
/// - settling_time_s is NaN when the last sample is still outside the 2 % band (`settled` false);
/// - for Δ = 0 there is no step: rise, overshoot and settling are NaN and both flags false.
struct StepMetrics {
  double rise_time_s{0.0};         ///< Time from 10 % to 90 % of Δ, linearly interpolated [s].
  double overshoot_percent{0.0};   ///< Peak excursion beyond the target in % of |Δ|, ≥ 0.
  double settling_time_s{0.0};     ///< From t₀ until y stays within ±2 % of |Δ| around the target [s].
  double steady_state_error{0.0};  ///< Mean |target − y| over the last 10 % of the time window.
  double final_value{0.0};         ///< y.back().
  bool rose{false};
  bool settled{false};
};

/// Computes StepMetrics of a sampled response. Offline analysis: throws ParameterError when t and y
/// differ in length, hold fewer than 2 samples, are not finite, or t is not strictly increasing.
[[nodiscard]] StepMetrics compute_step_metrics(std::span<const double> t, std::span<const double> y, double target);

/// Which body velocity is stepped; the other one is commanded to 0.
enum class StepKind { linear, angular };

/// Time series of a simulated step (samples at t = 0, dt, 2·dt, …, duration) and its metrics.
struct StepResponse {
  StepKind kind{StepKind::linear};
  double target{0.0};                    ///< Stepped velocity [m/s or rad/s].
  std::vector<double> time;              ///< [s]
  std::vector<double> linear_velocity;   ///< v [m/s]
  std::vector<double> angular_velocity;  ///< ω [rad/s]
  std::vector<double> left_voltage;      ///< Voltage applied over the step starting at this sample [V].
  std::vector<double> right_voltage;     ///< [V]
  StepMetrics metrics;                   ///< Of the stepped velocity against `target`.
  /// Mean |other velocity| over the last 10 % of the window (the robot turning in a linear step, or
  /// drifting in an angular step).
  double cross_axis_steady_state_error{0.0};
};

/// Simulates a velocity step of the simulated drive from rest (section 3.4) through the robots' own wheel
/// drivers (wheel_driver_step): every dt each wheel's driver gets its setpoint v_left = v − ω·l/2,
/// v_right = v + ω·l/2 and its measured ground speed. The last step is shortened so that the last sample
/// is at `duration` exactly. Throws ParameterError on invalid parameters (keys "drive", "nominal_motor",
/// "wheel_pid", "step.magnitude", "step.dt", "step.duration").
[[nodiscard]] StepResponse simulate_step_response(const DriveParams& simulated, const WheelDriverParams& driver,
                                                  StepKind kind, double magnitude, double dt, double duration);

}  // namespace formation
