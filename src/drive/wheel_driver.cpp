#include "formation/drive/wheel_driver.hpp"

#include <algorithm>

#include "formation/core/validation.hpp"

namespace formation {

DriveParams MotorConfig::simulated_drive(double wheel_base) const {
  return {apply_mismatch(nominal, left_mismatch), apply_mismatch(nominal, right_mismatch), body_mass, yaw_inertia,
          wheel_base};
}

DriveParams MotorConfig::nominal_drive(double wheel_base) const {
  return {nominal, nominal, body_mass, yaw_inertia, wheel_base};
}

void MotorConfig::validate(const std::string& prefix) const {
  nominal.validate(prefix);
  left_mismatch.validate(join_key(prefix, "left_mismatch"));
  right_mismatch.validate(join_key(prefix, "right_mismatch"));
  require_positive(join_key(prefix, "body_mass"), body_mass);
  require_positive(join_key(prefix, "yaw_inertia"), yaw_inertia);
  // The ranges of the scenario file's key table (src/io/scenario_file.cpp).
  require_in_range(join_key(prefix, "body_mass"), body_mass, 1e-3, 1e5);
  require_in_range(join_key(prefix, "yaw_inertia"), yaw_inertia, 1e-6, 1e5);
}

Eigen::Vector2d wheel_driver_step(const WheelDriverParams& params, WheelDriverState& state,
                                  const WheelSpeeds& setpoint, const Eigen::Vector2d& measured, double dt) {
  const double inertia_share = body_inertia_share(params.body_mass, params.nominal.wheel_radius);
  const auto control = [&](double target, double previous, double speed, PidState& pid) {
    // Clamped to the rail before the PID: the back-calculation would otherwise unwind the integrator by
    // what the feedforward alone asks beyond the supply (a step asks for an infinite rate).
    const double limit = params.nominal.max_voltage;
    const double feedforward =
        std::clamp(feedforward_voltage(params.nominal, target, (target - previous) / dt, inertia_share), -limit, limit);
    return wheel_control_step(params.mode, params.gains, pid, target, speed, feedforward, dt, limit).voltage;
  };
  const Eigen::Vector2d voltages(control(setpoint.left, state.setpoint.left, measured.x(), state.left),
                                 control(setpoint.right, state.setpoint.right, measured.y(), state.right));
  state.setpoint = setpoint;
  return voltages;
}

}  // namespace formation
