#pragma once
// The wheel drivers of one robot (paper section 2.4): from a (v, ω) command to each wheel's setpoint, and
// from the setpoint and the encoders to the motor voltages, by feedforward from the nominal motor plus
// the wheel PID. The simulated world and the step responses (Fig. 12–15) run this one driver.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "formation/core/kinematics.hpp"
#include "formation/core/parameters.hpp"
#include "formation/drive/motor.hpp"
#include "formation/drive/wheel_pid.hpp"

namespace formation {

/// The motors: the nominal model the controllers are designed for, and how far the simulated ones
/// differ from it (paper section 2.4).
struct MotorConfig {
  MotorParams nominal;
  MotorMismatch left_mismatch{kLeftMotorMismatch};
  MotorMismatch right_mismatch{kRightMotorMismatch};
  double body_mass{12.0};   ///< kg
  double yaw_inertia{0.6};  ///< kg·m²

  /// The simulated drive: the nominal motors with their mismatches, on a robot of `wheel_base`.
  [[nodiscard]] DriveParams simulated_drive(double wheel_base) const;
  /// The drive the controllers believe in.
  [[nodiscard]] DriveParams nominal_drive(double wheel_base) const;
  /// The nominal motor's constants (within about three decades of the default's either way, which spans
  /// hobby gear motors to wheel-hub drives), the body, then each side's mismatch factors.
  static const std::vector<Key<MotorConfig>>& keys();
  void validate(const std::string& prefix = "motor") const;
};

/// What the drivers of one robot know: the nominal motor they feed forward from, the PID gains and mode.
struct WheelDriverParams {
  MotorParams nominal;
  double body_mass{12.0};  ///< kg, part of the inertia the feedforward accelerates
  WheelPidGains gains;
  WheelControlMode mode{WheelControlMode::pid};
};

/// What the drivers of one robot remember between steps.
struct WheelDriverState {
  PidState left;
  PidState right;
  WheelSpeeds setpoint;  ///< the setpoint held over the last step, m/s
};

/// One step of both wheels' drivers: the voltages (left, right) that hold `setpoint` over the next `dt`,
/// given the measured wheel ground speeds. The feedforward covers the setpoint's steady state and its
/// rate of change since the last step, so that the wheels do not lag a ramp. Never throws.
[[nodiscard]] Eigen::Vector2d wheel_driver_step(const WheelDriverParams& params, WheelDriverState& state,
                                                const WheelSpeeds& setpoint, const Eigen::Vector2d& measured,
                                                double dt);

}  // namespace formation
