#pragma once
// The simulated robot's drive train (paper section 2.4): two armature-controlled DC motors coupled
// through the rigid body they push. The paper gives no motor model; every default here is the
// project's (docs/design.md, defect 8), and the simulated motors differ from the nominal one on purpose, as the
// paper's "designed a little differently to consider some error".

#include <Eigen/Core>
#include <string>
#include <vector>

#include "formation/core/parameters.hpp"

namespace formation {

/// One DC motor with its gearbox and wheel, as seen from the wheel shaft.
struct MotorParams {
  double resistance{1.5};         ///< Armature resistance R [Ω].
  double inductance{0.002};       ///< Armature inductance L [H]; L/R ≈ 1.3 ms.
  double torque_constant{0.5};    ///< Kt [N·m/A], at the wheel shaft (gear ratio included).
  double backemf_constant{0.5};   ///< Ke [V·s/rad], per wheel-shaft rad/s.
  double rotor_inertia{0.02};     ///< J [kg·m²], rotor and gearbox reflected to the wheel shaft.
  double viscous_friction{0.02};  ///< b [N·m·s/rad] at the wheel shaft.
  double wheel_radius{0.1};       ///< r [m].
  double max_voltage{24.0};       ///< Supply rail [V]; the driver clamps to ±max_voltage.

  /// Throws ParameterError naming `prefix.field`, the value and the limit; every field must be > 0.
  void validate(const std::string& prefix) const;
};

/// Multiplicative errors of a simulated motor against the nominal one (all dimensionless, > 0).
struct MotorMismatch {
  double resistance{1.0};
  double inductance{1.0};
  double torque_constant{1.0};
  double backemf_constant{1.0};
  double rotor_inertia{1.0};
  double viscous_friction{1.0};

  /// Each factor within kMismatch; `doc` names the constant it multiplies.
  static const std::vector<Key<MotorMismatch>>& keys();
  void validate(const std::string& prefix) const;
};

/// The nominal motor with each mismatched field multiplied by its factor; radius and rail unchanged.
[[nodiscard]] MotorParams apply_mismatch(const MotorParams& nominal, const MotorMismatch& mismatch);

/// Default error of the simulated left motor (section 2.4): weaker and draggier than nominal, so that
/// the feedforward alone leaves it about 9 % slow.
inline constexpr MotorMismatch kLeftMotorMismatch{
    .resistance = 1.15, .torque_constant = 0.9, .rotor_inertia = 1.2, .viscous_friction = 1.5};
/// Default error of the simulated right motor: slightly stronger than nominal (about 4.5 % fast).
inline constexpr MotorMismatch kRightMotorMismatch{
    .resistance = 0.9, .torque_constant = 1.05, .rotor_inertia = 0.9, .viscous_friction = 0.7};

/// Both motors and the body they carry.
struct DriveParams {
  MotorParams left;
  MotorParams right;
  double body_mass{12.0};   ///< m [kg], whole robot.
  double yaw_inertia{0.6};  ///< I [kg·m²] about the vertical axis through the wheel-axle centre.
  double wheel_base{0.5};   ///< l [m], distance between the wheels' contact points.

  void validate(const std::string& prefix) const;
};

/// The default simulated robot: nominal motors with kLeftMotorMismatch and kRightMotorMismatch.
[[nodiscard]] DriveParams default_simulated_drive();

/// Drive-train state.
struct DriveState {
  Eigen::Vector2d current{Eigen::Vector2d::Zero()};     ///< Armature currents (i_L, i_R) [A].
  Eigen::Vector2d wheel_rate{Eigen::Vector2d::Zero()};  ///< Wheel angular speeds (w_L, w_R) [rad/s].
};

/// Linear model of both motors and the rigid body, x = (i_L, i_R, w_L, w_R), u = (V_L, V_R), with no
/// wheel slip. Integrated exactly for voltages held over each step (zero-order hold).
class DifferentialDrive {
 public:
  using StateMatrix = Eigen::Matrix4d;
  using InputMatrix = Eigen::Matrix<double, 4, 2>;

  /// Validates `params` (keys under "drive") and `dt` (key "drive.dt"); throws ParameterError.
  DifferentialDrive(const DriveParams& params, double dt);

  /// Advances by dt with the voltages held constant. Voltages are clamped to each motor's rail, and a
  /// non-finite voltage is taken as 0 V (driver off), so that a control loop never sees a throw.
  [[nodiscard]] DriveState advance(const DriveState& state, const Eigen::Vector2d& voltages) const;

  /// dx/dt = A·x + B·u of the continuous model, for a caller's own integrator; no clamping.
  [[nodiscard]] Eigen::Vector4d derivative(const Eigen::Vector4d& x, const Eigen::Vector2d& voltages) const;

  /// Ground speeds of the wheels (r_L·w_L, r_R·w_R) [m/s].
  [[nodiscard]] Eigen::Vector2d wheel_linear_speeds(const DriveState& state) const;
  /// Body forward speed v = (r_L·w_L + r_R·w_R)/2 [m/s].
  [[nodiscard]] double linear_velocity(const DriveState& state) const;
  /// Body yaw rate ω = (r_R·w_R − r_L·w_L)/l [rad/s], positive to the left.
  [[nodiscard]] double angular_velocity(const DriveState& state) const;

  [[nodiscard]] const DriveParams& params() const noexcept { return params_; }
  [[nodiscard]] double dt() const noexcept { return dt_; }
  [[nodiscard]] const StateMatrix& a() const noexcept { return a_; }
  [[nodiscard]] const InputMatrix& b() const noexcept { return b_; }
  /// Discrete transition x⁺ = Φ·x + Γ·u over dt.
  [[nodiscard]] const StateMatrix& phi() const noexcept { return phi_; }
  [[nodiscard]] const InputMatrix& gamma() const noexcept { return gamma_; }

  [[nodiscard]] static Eigen::Vector4d to_vector(const DriveState& state);
  [[nodiscard]] static DriveState from_vector(const Eigen::Vector4d& x);

 private:
  DriveParams params_;
  double dt_;
  StateMatrix a_;
  InputMatrix b_;
  StateMatrix phi_;
  InputMatrix gamma_;
};

/// Feedforward voltage of one wheel from a (nominal) motor model (section 2.4): the steady-state
/// voltage R·b·w/Kt + Ke·w that holds the wheel at `linear_speed` (w = v/r), plus R·(J + J_body)·ẇ/Kt
/// when an acceleration is given, with `body_inertia_share` the body inertia this wheel carries
/// (see body_inertia_share()). Pure formula for the control loop: `motor` must have been validated.
[[nodiscard]] double feedforward_voltage(const MotorParams& motor, double linear_speed,
                                         double linear_acceleration = 0.0, double body_inertia_share = 0.0);

/// The steady-state voltage that holds a wheel at `linear_speed` [m/s]: feedforward_voltage() with no
/// acceleration term.
[[nodiscard]] double steady_state_voltage(const MotorParams& motor, double linear_speed);

/// Half the body mass reflected to one wheel shaft, m·r²/2 [kg·m²]: the load each wheel accelerates when
/// the robot drives straight.
[[nodiscard]] double body_inertia_share(double body_mass, double wheel_radius);

}  // namespace formation
