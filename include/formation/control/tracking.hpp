#pragma once
// Trajectory tracking for a differential-drive robot: feedforward (v, ω) from the reference plus
// feedback on the error of the estimated pose (Kanayama et al., "A stable tracking control method for
// an autonomous mobile robot", ICRA 1990).

#include <span>
#include <string>
#include <vector>

#include "formation/core/parameters.hpp"

#include "formation/planning/path.hpp"
#include "formation/planning/trajectory.hpp"

namespace formation {

/// Defaults from a sweep of (k_x, k_y, k_θ) over {1, 2, 3} × {0.5, 1, 2} × {1.5, 2, 2.5, 3} on the
/// default scenario: the best noiseless tracking (≤ 8 mm) that does not raise the formation error under
/// the default UWB noise; stiffer lateral gains pass more of the estimate's noise to the wheels.
struct TrackingGains {
  double k_x{2.0};      ///< 1/s, along-track error to speed
  double k_y{0.5};      ///< 1/m², cross-track error to turn rate (scaled by v_ref)
  double k_theta{1.5};  ///< 1/m, heading error to turn rate (scaled by v_ref)

  static const std::vector<Key<TrackingGains>>& keys();
  void validate(const std::string& prefix = "control") const;
};

/// The pose error in the robot's frame: e_x ahead, e_y to the left, e_θ wrapped to (−π, π].
struct TrackingError {
  double along{0.0};
  double cross{0.0};
  double heading{0.0};
};

/// The sines and cosines are the data-parallel kernels' (docs/design.md, "The data-parallel core"): within
/// 3e-16 of std::sin and std::cos for |angle| ≤ 20 rad, the same bits on every instruction set.
[[nodiscard]] TrackingError tracking_error(const Pose2& reference, const Pose2& estimate);

/// Kanayama's law: v = v_r·cos e_θ + k_x·e_x, ω = ω_r + v_r·(k_y·e_y + k_θ·sin e_θ). Locally
/// exponentially stable for v_r > 0; a pure function of its arguments: kanayama_controls on one robot.
[[nodiscard]] VelocityCommand kanayama_control(const ReferenceState& reference, const Pose2& estimate,
                                               const TrackingGains& gains);

/// kanayama_control over arrays of robots, out[i] from (references[i], estimates[i]): a SIMD kernel whose
/// lanes give the same bits on every instruction set, for any vector width and any split of the arrays.
/// The spans have one size (else std::invalid_argument).
void kanayama_controls(std::span<const ReferenceState> references, std::span<const Pose2> estimates,
                       const TrackingGains& gains, std::span<VelocityCommand> out);

/// Scales (v, ω) down uniformly, keeping the curvature, so that no wheel exceeds `max_wheel_speed`.
[[nodiscard]] VelocityCommand limit_wheel_speeds(const VelocityCommand& command, double wheel_base,
                                                 double max_wheel_speed);

}  // namespace formation
