#pragma once
// The wheel speed controller of the paper's section 2.4: one PID per wheel on the wheel's ground
// speed, added to a feedforward voltage from the nominal motor. A free function over an explicit
// state, so that the simulator, the runtime and the tests call the same law.

#include <string>
#include <vector>

#include "formation/core/enum_names.hpp"
#include "formation/core/parameters.hpp"

namespace formation {

/// Gains of the wheel speed PID on the ground-speed error e = v_ref − v [m/s], output in volts.
///
/// How the defaults were tuned: a grid search (kp 20…60 step 5, ki 20…300 step 10, kd ∈ {0, 0.1,
/// 0.25}, antiwindup_gain ∈ {1, 2, 2.5, 5, 10}, setpoint_weight 0.5…1 step 0.05) with the feedforward
/// from the nominal MotorParams (steady state only, without the rate term the robots' wheel driver
/// adds), dt = 10 ms, over a 1 m/s linear and a 0.5 rad/s angular step of 5 s.
/// Criterion: the smallest sum of the two 2 % settling times on default_simulated_drive(), subject to
/// overshoot ≤ 1.5 % and steady-state error ≤ 1e-4 m/s and ≤ 1e-5 rad/s on three drives (the default
/// mismatch, no mismatch, and the two mismatches swapped). kp is capped at 60 V/(m/s), so that a
/// 0.1 m/s error asks for a quarter of the 24 V rail. 11268 points met the constraints; the best, on
/// the default drive: linear step rise 0.118 s, overshoot 0.72 %, settling 0.184 s, steady-state error
/// 1.4e-6 m/s; angular step rise 0.061 s, overshoot 1.16 %, settling 0.106 s, steady-state error
/// 1.0e-6 rad/s (feedforward alone: 2.2e-2 m/s and 1.1e-2 rad/s, never within 2 %). Through the
/// robots' wheel driver (wheel_driver.hpp), which also feeds forward the setpoint's rate, docs/simulation.md gives
/// the step responses the simulation runs. As in the paper's
/// section 2.4, P does the work and a little I removes the mismatch; D on the measured speed only
/// adds apparent inertia to this first-order plant (kd = 0.25 was slower with more overshoot), so
/// kd is 0 by default. antiwindup_gain ≈ ki/kp = 1/Ti is the usual T_t = Ti choice for a PI.
struct WheelPidGains {
  double kp{60.0};                      ///< Proportional gain [V/(m/s)].
  double ki{120.0};                     ///< Integral gain [V/m] (volts per m/s of error per second).
  double kd{0.0};                       ///< Derivative gain on the measured speed [V·s²/m].
  double derivative_filter_time{0.01};  ///< Time constant of the derivative's first-order filter [s].
  /// Back-calculation gain 1/T_t [1/s]: while the output is clamped the integrator is pulled back by
  /// k_b·(u − u_unsat)·dt. 0 turns anti-windup off (for comparison only).
  double antiwindup_gain{2.5};
  /// Setpoint weight b ∈ [0, 1] of the proportional term, kp·(b·v_ref − v) (two-degree-of-freedom
  /// PID). The feedforward already supplies the nominal voltage; with b = 1 the PI zero, which always
  /// lies slower than the closed-loop poles, overshoots the step by 3–5 %. b does not enter the loop
  /// gain, so disturbance rejection and stability are those of b = 1.
  double setpoint_weight{0.95};

  /// Every gain within [0, 1e4] in its unit, the derivative filter within [0, 100] s.
  static const std::vector<Key<WheelPidGains>>& keys();
  /// Throws ParameterError naming `prefix.field`, the value and the limit: every gain ≥ 0, the
  /// setpoint weight within [0, 1].
  void validate(const std::string& prefix) const;
};

/// Controller memory of one wheel. A default-constructed state is a controller that has not run yet.
struct PidState {
  double integral{0.0};              ///< Integral term [V], anti-windup included.
  double previous_measurement{0.0};  ///< Last measured speed [m/s].
  double filtered_derivative{0.0};   ///< Filtered d(measurement)/dt [m/s²].
  bool primed{false};                ///< False until the first valid step has stored a measurement.
};

struct PidOutput {
  double voltage{0.0};              ///< Command after clamping to ±voltage_limit [V].
  double unsaturated_voltage{0.0};  ///< Feedforward + P + I + D before clamping [V].
  bool saturated{false};            ///< The clamp was active.
  bool valid{true};                 ///< False if an input was non-finite or dt, limit ≤ 0; voltage is 0.
};

/// One step of the wheel PID (section 2.4), never throws:
/// u = ff + kp·(b·setpoint − measurement) + I − kd·ẏ_f, clamped to ±voltage_limit, with
/// I the integral of ki·e, e = setpoint − measurement.
/// - The integral is updated with the current error (backward Euler), I += ki·e·dt.
/// - The derivative acts on the measurement, not the error, so a setpoint step does not kick the
///   output; ẏ_f is the backward-Euler first-order filter Tf·dẏ_f/dt + ẏ_f = dy/dt. The first step has
///   no previous measurement and uses ẏ_f = 0.
/// - Anti-windup by back-calculation, I += min(k_b·dt, 1)·(u − u_unsat): unlike conditional
///   integration, it keeps the integrator consistent with the voltage actually applied (the feedforward
///   included), so it unwinds at once when the error changes sign instead of holding a stale value.
///   The factor is capped at 1 (dead-beat reset) so that any dt stays stable.
/// On invalid input the output is 0 V with `valid` false, and `state` is left unchanged.
[[nodiscard]] PidOutput pid_step(const WheelPidGains& gains, PidState& state, double setpoint, double measurement,
                                 double feedforward, double dt, double voltage_limit);

/// How a wheel is driven: with the PID plus feedforward, or (the paper's "without PID") by the
/// nominal feedforward alone.
enum class WheelControlMode { pid, feedforward_only };

[[nodiscard]] std::string to_string(WheelControlMode mode);

inline constexpr EnumName<WheelControlMode> kWheelControlModeNames[]{
    {WheelControlMode::pid, "pid"}, {WheelControlMode::feedforward_only, "feedforward_only"}};

/// One control step in either mode: pid_step() for `pid`; for `feedforward_only` the feedforward
/// clamped to ±voltage_limit, with `state` untouched. Never throws.
[[nodiscard]] PidOutput wheel_control_step(WheelControlMode mode, const WheelPidGains& gains, PidState& state,
                                           double setpoint, double measurement, double feedforward, double dt,
                                           double voltage_limit);

}  // namespace formation
