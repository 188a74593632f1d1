#include "formation/drive/wheel_pid.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

#include "formation/core/validation.hpp"

namespace formation {
namespace {

constexpr std::array<std::pair<const char*, double WheelPidGains::*>, 5> kGainFields{{
    {"kp", &WheelPidGains::kp},
    {"ki", &WheelPidGains::ki},
    {"kd", &WheelPidGains::kd},
    {"derivative_filter_time", &WheelPidGains::derivative_filter_time},
    {"antiwindup_gain", &WheelPidGains::antiwindup_gain},
}};

bool inputs_valid(double setpoint, double measurement, double feedforward, double dt, double voltage_limit) {
  // voltage_limit may be +∞ (no clamp); NaN fails the comparison.
  return std::isfinite(setpoint) && std::isfinite(measurement) && std::isfinite(feedforward) &&
         std::isfinite(dt) && dt > 0.0 && voltage_limit > 0.0;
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

void WheelPidGains::validate(const std::string& prefix) const {
  for (const auto& [name, member] : kGainFields) require_non_negative(join_key(prefix, name), this->*member);
  require_in_range(join_key(prefix, "setpoint_weight"), setpoint_weight, 0.0, 1.0);
  // The ranges of the scenario file's key table (src/io/scenario_file.cpp): every gain at most 1e4 in
  // its unit, the derivative filter at most 100 s.
  for (const auto& [name, member] : kGainFields) {
    const double limit = std::string_view(name) == "derivative_filter_time" ? 100.0 : 1e4;
    require_in_range(join_key(prefix, name), this->*member, 0.0, limit);
  }
}

PidOutput pid_step(const WheelPidGains& gains, PidState& state, double setpoint, double measurement,
                   double feedforward, double dt, double voltage_limit) {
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
