#include "formation/drive/wheel_pid.hpp"

#include <algorithm>
#include <cmath>

#include "formation/core/validation.hpp"

namespace formation {
namespace {

bool inputs_valid(double setpoint, double measurement, double feedforward, double dt, double voltage_limit) {
  // voltage_limit may be +∞ (no clamp); NaN fails the comparison.
  return std::isfinite(setpoint) && std::isfinite(measurement) && std::isfinite(feedforward) && std::isfinite(dt) &&
         dt > 0.0 && voltage_limit > 0.0;
}

PidOutput clamp_output(double unsaturated, double voltage_limit) {
  PidOutput out;
  out.unsaturated_voltage = unsaturated;
  out.voltage = std::clamp(unsaturated, -voltage_limit, voltage_limit);
  out.saturated = out.voltage != unsaturated;
  return out;
}

PidOutput invalid_output() {
  PidOutput out;
  out.valid = false;
  return out;
}

}  // namespace

const std::vector<Key<WheelPidGains>>& WheelPidGains::keys() {
  using P = WheelPidGains;
  static const std::vector<Key<P>> keys{
      real_key<P>("kp", "V/(m/s)", "wheel PID proportional gain", kGain, &P::kp),
      real_key<P>("ki", "V/m", "integral gain", kGain, &P::ki),
      real_key<P>("kd", "V s^2/m", "derivative gain, on the measurement", kGain, &P::kd),
      real_key<P>("derivative_filter_time", "s", "first-order filter of the derivative", bounds(0.0, 100.0),
                  &P::derivative_filter_time),
      real_key<P>("antiwindup_gain", "1/s", "back-calculation gain", kGain, &P::antiwindup_gain),
      real_key<P>("setpoint_weight", "", "weight of the setpoint in the proportional term", kProbability,
                  &P::setpoint_weight),
  };
  return keys;
}

void WheelPidGains::validate(const std::string& prefix) const { validate_keys(*this, prefix, keys()); }

PidOutput pid_step(const WheelPidGains& gains, PidState& state, double setpoint, double measurement, double feedforward,
                   double dt, double voltage_limit) {
  if (!inputs_valid(setpoint, measurement, feedforward, dt, voltage_limit)) return invalid_output();

  const double error = setpoint - measurement;
  const double tf = gains.derivative_filter_time;
  const double derivative =
      state.primed ? (tf * state.filtered_derivative + (measurement - state.previous_measurement)) / (tf + dt) : 0.0;
  const double integral = state.integral + gains.ki * error * dt;
  const double proportional = gains.kp * (gains.setpoint_weight * setpoint - measurement);
  const PidOutput out = clamp_output(feedforward + proportional + integral - gains.kd * derivative, voltage_limit);

  const double tracking = std::min(gains.antiwindup_gain * dt, 1.0);
  state.integral = integral + tracking * (out.voltage - out.unsaturated_voltage);
  state.filtered_derivative = derivative;
  state.previous_measurement = measurement;
  state.primed = true;
  return out;
}

std::string to_string(WheelControlMode mode) { return enum_name<WheelControlMode>(kWheelControlModeNames, mode); }

PidOutput wheel_control_step(WheelControlMode mode, const WheelPidGains& gains, PidState& state, double setpoint,
                             double measurement, double feedforward, double dt, double voltage_limit) {
  if (mode == WheelControlMode::pid) {
    return pid_step(gains, state, setpoint, measurement, feedforward, dt, voltage_limit);
  }
  if (!inputs_valid(setpoint, measurement, feedforward, dt, voltage_limit)) return invalid_output();
  return clamp_output(feedforward, voltage_limit);
}

}  // namespace formation
