#include "formation/drive/motor.hpp"

#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

#include "formation/core/validation.hpp"

namespace formation {
namespace {

/// A field that must be > 0 and within [min, max].
template <typename Struct>
struct PositiveField {
  const char* name;
  double Struct::*member;
  double min;
  double max;
};

template <typename Struct, std::size_t N>
void require_all_positive(const Struct& value, const std::string& prefix,
                          const std::array<PositiveField<Struct>, N>& fields) {
  for (const auto& field : fields) require_positive(join_key(prefix, field.name), value.*field.member);
  for (const auto& field : fields)
    require_in_range(join_key(prefix, field.name), value.*field.member, field.min, field.max);
}

// The ranges: MotorConfig::keys() declares the nominal motor's (the scenario's motor keys), each
// constant within about three decades of the default. The same struct holds a simulated motor, the
// nominal one times its mismatch factors (each within [0.01, 100]), so the mismatched constants may
// be a hundred times beyond the nominal range either way.
constexpr std::array<PositiveField<MotorParams>, 8> kMotorFields{{
    {"resistance", &MotorParams::resistance, 1e-5, 1e5},
    {"inductance", &MotorParams::inductance, 1e-8, 100.0},
    {"torque_constant", &MotorParams::torque_constant, 1e-5, 1e5},
    {"backemf_constant", &MotorParams::backemf_constant, 1e-5, 1e5},
    {"rotor_inertia", &MotorParams::rotor_inertia, 1e-8, 1e4},
    {"viscous_friction", &MotorParams::viscous_friction, 1e-8, 1e4},
    {"wheel_radius", &MotorParams::wheel_radius, 1e-3, 10.0},
    {"max_voltage", &MotorParams::max_voltage, 0.1, 1000.0},
}};

constexpr std::array<PositiveField<DriveParams>, 3> kBodyFields{{
    {"body_mass", &DriveParams::body_mass, 1e-3, 1e5},
    {"yaw_inertia", &DriveParams::yaw_inertia, 1e-6, 1e5},
    {"wheel_base", &DriveParams::wheel_base, 1e-3, 100.0},
}};

double clamp_voltage(double voltage, double rail) {
  if (!std::isfinite(voltage)) return 0.0;
  return std::clamp(voltage, -rail, rail);
}

}  // namespace

void MotorParams::validate(const std::string& prefix) const { require_all_positive(*this, prefix, kMotorFields); }

const std::vector<Key<MotorMismatch>>& MotorMismatch::keys() {
  using P = MotorMismatch;
  static const std::vector<Key<P>> keys{
      real_key<P>("resistance", "", "resistance", kMismatch, &P::resistance),
      real_key<P>("inductance", "", "inductance", kMismatch, &P::inductance),
      real_key<P>("torque_constant", "", "torque constant", kMismatch, &P::torque_constant),
      real_key<P>("backemf_constant", "", "back-EMF constant", kMismatch, &P::backemf_constant),
      real_key<P>("rotor_inertia", "", "rotor inertia", kMismatch, &P::rotor_inertia),
      real_key<P>("viscous_friction", "", "friction", kMismatch, &P::viscous_friction),
  };
  return keys;
}

void MotorMismatch::validate(const std::string& prefix) const { validate_keys(*this, prefix, keys()); }

MotorParams apply_mismatch(const MotorParams& nominal, const MotorMismatch& mismatch) {
  MotorParams out = nominal;
  out.resistance *= mismatch.resistance;
  out.inductance *= mismatch.inductance;
  out.torque_constant *= mismatch.torque_constant;
  out.backemf_constant *= mismatch.backemf_constant;
  out.rotor_inertia *= mismatch.rotor_inertia;
  out.viscous_friction *= mismatch.viscous_friction;
  return out;
}

void DriveParams::validate(const std::string& prefix) const {
  left.validate(join_key(prefix, "left"));
  right.validate(join_key(prefix, "right"));
  require_all_positive(*this, prefix, kBodyFields);
}

DriveParams default_simulated_drive() {
  const MotorParams nominal;
  DriveParams drive;
  drive.left = apply_mismatch(nominal, kLeftMotorMismatch);
  drive.right = apply_mismatch(nominal, kRightMotorMismatch);
  return drive;
}

DifferentialDrive::DifferentialDrive(const DriveParams& params, double dt) : params_(params), dt_(dt) {
  params_.validate("drive");
  require_positive("drive.dt", dt);

  // Eliminating the contact forces F_j between m·v̇ = F_L + F_R, I·ω̇ = (F_R − F_L)·l/2 and the wheels'
  // J_j·ẇ_j = Kt_j·i_j − b_j·w_j − r_j·F_j gives M·ẇ = Kt·i − b·w, M = diag(J) + diag(r)·K·diag(r),
  // K = [[m/4 + I/l², m/4 − I/l²], [m/4 − I/l², m/4 + I/l²]]; with L·di/dt = V − R·i − Ke·w that is
  // A = [[−R/L, −Ke/L], [M⁻¹·Kt, −M⁻¹·b]] and B = [[1/L], [0]] in 2×2 blocks.
  const MotorParams& l = params_.left;
  const MotorParams& r = params_.right;
  const double m4 = params_.body_mass / 4.0;
  const double il2 = params_.yaw_inertia / (params_.wheel_base * params_.wheel_base);
  Eigen::Matrix2d k;
  k << m4 + il2, m4 - il2, m4 - il2, m4 + il2;
  const Eigen::Vector2d radius(l.wheel_radius, r.wheel_radius);
  const Eigen::Matrix2d mass = Eigen::Vector2d(l.rotor_inertia, r.rotor_inertia).asDiagonal().toDenseMatrix() +
                               radius.asDiagonal() * k * radius.asDiagonal();
  const Eigen::Matrix2d mass_inv = mass.inverse();

  a_.setZero();
  b_.setZero();
  a_(0, 0) = -l.resistance / l.inductance;
  a_(1, 1) = -r.resistance / r.inductance;
  a_(0, 2) = -l.backemf_constant / l.inductance;
  a_(1, 3) = -r.backemf_constant / r.inductance;
  a_.block<2, 2>(2, 0) = mass_inv * Eigen::Vector2d(l.torque_constant, r.torque_constant).asDiagonal();
  a_.block<2, 2>(2, 2) = -mass_inv * Eigen::Vector2d(l.viscous_friction, r.viscous_friction).asDiagonal();
  b_(0, 0) = 1.0 / l.inductance;
  b_(1, 1) = 1.0 / r.inductance;

  // The electrical pole (L/R ≈ 1 ms) is an order of magnitude faster than a 10 ms control step, where
  // explicit Euler diverges; exp([[A, B], [0, 0]]·dt) = [[Φ, Γ], [0, I]] is exact for held voltages.
  Eigen::Matrix<double, 6, 6> augmented = Eigen::Matrix<double, 6, 6>::Zero();
  augmented.block<4, 4>(0, 0) = a_ * dt_;
  augmented.block<4, 2>(0, 4) = b_ * dt_;
  const Eigen::Matrix<double, 6, 6> exponential = augmented.exp();
  phi_ = exponential.block<4, 4>(0, 0);
  gamma_ = exponential.block<4, 2>(0, 4);
}

DriveState DifferentialDrive::advance(const DriveState& state, const Eigen::Vector2d& voltages) const {
  const Eigen::Vector2d u(clamp_voltage(voltages.x(), params_.left.max_voltage),
                          clamp_voltage(voltages.y(), params_.right.max_voltage));
  return from_vector(phi_ * to_vector(state) + gamma_ * u);
}

Eigen::Vector4d DifferentialDrive::derivative(const Eigen::Vector4d& x, const Eigen::Vector2d& voltages) const {
  return a_ * x + b_ * voltages;
}

Eigen::Vector2d DifferentialDrive::wheel_linear_speeds(const DriveState& state) const {
  return {params_.left.wheel_radius * state.wheel_rate.x(), params_.right.wheel_radius * state.wheel_rate.y()};
}

double DifferentialDrive::linear_velocity(const DriveState& state) const {
  const Eigen::Vector2d speeds = wheel_linear_speeds(state);
  return 0.5 * (speeds.x() + speeds.y());
}

double DifferentialDrive::angular_velocity(const DriveState& state) const {
  const Eigen::Vector2d speeds = wheel_linear_speeds(state);
  return (speeds.y() - speeds.x()) / params_.wheel_base;
}

Eigen::Vector4d DifferentialDrive::to_vector(const DriveState& state) {
  return {state.current.x(), state.current.y(), state.wheel_rate.x(), state.wheel_rate.y()};
}

DriveState DifferentialDrive::from_vector(const Eigen::Vector4d& x) {
  DriveState state;
  state.current = x.head<2>();
  state.wheel_rate = x.tail<2>();
  return state;
}

double feedforward_voltage(const MotorParams& motor, double linear_speed, double linear_acceleration,
                           double body_inertia_share) {
  const double rate = linear_speed / motor.wheel_radius;
  const double rate_derivative = linear_acceleration / motor.wheel_radius;
  const double torque = motor.viscous_friction * rate + (motor.rotor_inertia + body_inertia_share) * rate_derivative;
  return motor.resistance * torque / motor.torque_constant + motor.backemf_constant * rate;
}

double steady_state_voltage(const MotorParams& motor, double linear_speed) {
  return feedforward_voltage(motor, linear_speed);
}

double body_inertia_share(double body_mass, double wheel_radius) {
  return 0.5 * body_mass * wheel_radius * wheel_radius;
}

}  // namespace formation
