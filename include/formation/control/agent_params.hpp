#pragma once
// What the software on one robot is configured with: its control law and gains, the limits of its
// wheels, its control step, its UWB anchors and its pose filter. Nothing of the scenario file or the plan.

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "formation/control/pursuit.hpp"
#include "formation/control/safety_filter.hpp"
#include "formation/control/tracking.hpp"
#include "formation/core/enum_names.hpp"
#include "formation/core/parameters.hpp"
#include "formation/localization/pose_ekf.hpp"
#include "formation/localization/uwb.hpp"

namespace formation {

enum class ControlMode {
  closed_loop,  ///< feedforward plus feedback on the estimated pose; followers from their parent's broadcast frame
  open_loop,    ///< the paper: reference speeds only; followers' speeds by eq 22–25 from the parent's UWB poses
};

[[nodiscard]] std::string to_string(ControlMode mode);

inline constexpr EnumName<ControlMode> kControlModeNames[]{{ControlMode::closed_loop, "closed_loop"},
                                                           {ControlMode::open_loop, "open_loop"}};

/// The control law of every robot: the scenario file's `control` keys that the robots run.
struct ControlParams {
  ControlMode mode{ControlMode::closed_loop};
  TrackingLaw law{TrackingLaw::kanayama};  ///< closed_loop's law; open_loop has none
  TrackingGains gains;
  double parent_timeout{0.5};  ///< s without a parent's state before a follower brakes to a stop
  /// Hz at which a parent broadcasts its state to its followers; none: every control step (1/dt), so that
  /// a lost state costs one step, and in open_loop mode the UWB rate, on the ranging steps (the paper's
  /// followers differentiate their leader's fixes). A whole number of control steps per broadcast
  /// (Scenario::validate).
  std::optional<double> broadcast_rate;
  double max_decel{0.5};       ///< m/s², braking when the parent is lost
  /// m; open_loop followers differentiate their desired positions over chords at least this long
  double open_loop_min_chord{0.5};
  PursuitParams pursuit;  ///< the pursuit laws' parameters (control.pursuit.*)

  /// mode, law, the gains' keys (k_x, k_y, k_theta), leader_timeout, broadcast_rate, max_decel, open_loop_min_chord,
  /// pursuit.*.
  static const std::vector<Key<ControlParams>>& keys();
  void validate(const std::string& prefix = "control") const;
};

struct AgentParams {
  ControlParams control;
  double wheel_base{0.5};       ///< l, m
  double max_wheel_speed{2.5};  ///< m/s: commands are scaled down to keep both wheels within it
  double dt{0.01};              ///< s, the control step
  UwbParams uwb;                ///< the anchors, the tag and the ranges' noise the fixes assume
  EkfParams ekf;
  SafetyParams safety;  ///< the filter against the neighbours it hears
  double radius{0.3};   ///< m, the robot's footprint (robot.radius)
  /// What the filter also keeps clear of: the scenario's obstacles and arena (null: none).
  std::shared_ptr<const ObstacleField> obstacles;

  /// Throws ParameterError naming the key ("control.k_x", "uwb.rate", "ekf.gate", "wheel_base").
  void validate() const;
  /// s between a parent's broadcasts: a whole number of control steps (broadcast_period).
  [[nodiscard]] double broadcast_interval() const noexcept;
  /// s for which a follower carries its parent's newest state with the state's own accelerations, a gap
  /// beyond (extrapolate_over_gap): 1.5 broadcast periods, and at least 1.5 UWB periods (0.15 s at 10 Hz).
  /// The accelerations are the parent's reference's, smooth over far longer, and a link's latency makes
  /// every state that late: dropped sooner, the followers' feedforward would lose them.
  [[nodiscard]] double parent_horizon() const noexcept;
};

/// Control steps of `dt` s from one of a parent's broadcasts to the next at `rate` Hz (none: 1, every
/// control step, in `mode` closed_loop; the ranging period of `uwb_rate` Hz in open_loop), rounded to a whole
/// number (Scenario::validate refuses a rate that is not one) and at least 1.
[[nodiscard]] std::size_t broadcast_period(std::optional<double> rate, ControlMode mode, double uwb_rate,
                                           double dt) noexcept;

/// Whether a parent broadcasts at step `step` (0, 1, ...) of a run: every `period`-th step from the first,
/// in the simulator and in the DDS nodes alike.
[[nodiscard]] constexpr bool broadcasts_at(std::size_t step, std::size_t period) noexcept { return step % period == 0; }

}  // namespace formation
