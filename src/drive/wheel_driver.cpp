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

const std::vector<Key<MotorConfig>>& MotorConfig::keys() {
  using P = MotorConfig;
  static const std::vector<Key<P>> keys = [] {
    // The constants are at the wheel shaft, gear ratio included.
    const auto nominal = [](double MotorParams::*member) {
      return [member](P& p) -> double& { return p.nominal.*member; };
    };
    std::vector<Key<P>> k{
        real_key<P>("resistance", "ohm", "nominal armature resistance", positive(1e-3, 1e3),
                    nominal(&MotorParams::resistance)),
        real_key<P>("inductance", "H", "nominal armature inductance", positive(1e-6, 1.0),
                    nominal(&MotorParams::inductance)),
        real_key<P>("torque_constant", "N m/A", "at the wheel shaft", positive(1e-3, 1e3),
                    nominal(&MotorParams::torque_constant)),
        real_key<P>("backemf_constant", "V s/rad", "at the wheel shaft", positive(1e-3, 1e3),
                    nominal(&MotorParams::backemf_constant)),
        real_key<P>("rotor_inertia", "kg m^2", "rotor and gearbox at the wheel shaft", positive(1e-6, 100.0),
                    nominal(&MotorParams::rotor_inertia)),
        real_key<P>("viscous_friction", "N m s/rad", "at the wheel shaft", positive(1e-6, 100.0),
                    nominal(&MotorParams::viscous_friction)),
        real_key<P>("wheel_radius", "m", "", positive(1e-3, 10.0), nominal(&MotorParams::wheel_radius)),
        real_key<P>("max_voltage", "V", "supply rail; commands are clamped to it", positive(0.1, 1000.0),
                    nominal(&MotorParams::max_voltage)),
        real_key<P>("body_mass", "kg", "whole robot", positive(1e-3, 1e5), &P::body_mass),
        real_key<P>("yaw_inertia", "kg m^2", "about the vertical axis", positive(1e-6, 1e5), &P::yaw_inertia),
    };
    for (const auto& [side, member] : {std::pair{"left", &P::left_mismatch}, std::pair{"right", &P::right_mismatch}}) {
      const std::size_t first = k.size();
      append_keys(k, std::string(side) + "_mismatch", MotorMismatch::keys(), member);
      for (std::size_t i = first; i < k.size(); ++i)
        k[i].doc = "simulated " + std::string(side) + " motor's factor on the nominal " + k[i].doc;
    }
    return k;
  }();
  return keys;
}

void MotorConfig::validate(const std::string& prefix) const { validate_keys(*this, prefix, keys()); }

Eigen::Vector2d wheel_driver_step(const WheelDriverParams& params, WheelDriverState& state, const WheelSpeeds& setpoint,
                                  const Eigen::Vector2d& measured, double dt) {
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
