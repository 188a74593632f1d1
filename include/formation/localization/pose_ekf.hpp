#pragma once
// Pose estimation for a differential-drive robot: wheel odometry fused with UWB position fixes
// (paper section 2.2 and 3.2). UWB measures position only; the heading becomes observable from the
// motion, which is why the fixes go through a filter instead of straight to the controllers.

#include <Eigen/Core>

#include <span>
#include <string>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/core/enum_names.hpp"
#include "formation/core/kinematics.hpp"
#include "formation/core/parameters.hpp"

namespace formation {

/// How UWB ranges enter the pose filter.
enum class UwbUpdate {
  fix,     ///< one least-squares fix per round of ranges, fused as a position (loosely coupled)
  ranges,  ///< each range fused on its own as it arrives (tightly coupled), with Huber weights and biases
};

[[nodiscard]] std::string to_string(UwbUpdate update);

inline constexpr EnumName<UwbUpdate> kUwbUpdateNames[]{{UwbUpdate::fix, "fix"}, {UwbUpdate::ranges, "ranges"}};

/// Noise model and initial uncertainty of PoseEkf. SI units; every field has a default.
struct EkfParams {
  /// [m/s] standard deviation of one odometry linear-speed reading, held over one predict() step.
  double speed_noise_std = 0.05;
  /// [rad/s] standard deviation of one odometry angular-rate reading, held over one predict() step.
  double yaw_rate_noise_std = 0.02;
  /// [m] per axis, used by initialize(pose) and at construction: a robot placed at its start pose knows
  /// it to a few centimetres.
  double initial_position_std = 0.05;
  double initial_heading_std = deg_to_rad(1.0);  ///< [rad] and its heading to about a degree
  /// Mahalanobis gate on the squared innovation distance, χ²(2 dof) at 0.999 = −2·ln(0.001).
  double gate = 13.815510557964274;
  /// Fixes (fix mode) or ranges (ranges mode) refused by the gate in a row before the filter is judged
  /// lost and re-initialised from a robust fix: half a second of fixes at 10 Hz.
  int reinit_after = 5;
  UwbUpdate update = UwbUpdate::fix;
  /// ranges mode: gate on one range's squared normalised innovation, χ²(1 dof) at 0.999.
  double range_gate = 10.827566170662733;
  /// ranges mode: a range whose normalised innovation |e| exceeds k is weighted k/|e| (Huber), its
  /// variance inflated by |e|/k, so that the heavy tail of NLOS ranges pulls the estimate linearly, not
  /// quadratically. 1.345 is Huber's 95 % efficiency at the Gaussian.
  double huber_k = 1.345;
  /// [m/√s] random walk of the position on top of odometry: the motion model of a log without odometry.
  double position_walk_std = 0.0;
  /// [rad/√s] random walk of the heading on top of odometry.
  double heading_walk_std = 0.0;
  /// [s] ranges mode: the latest range per anchor at most this old makes the robust fix the filter
  /// starts from and re-initialises from.
  double fix_window = 0.5;

  static const std::vector<Key<EkfParams>>& keys();
  /// Throws ParameterError naming the dotted key ("ekf.gate"), the value and the limit.
  void validate(const std::string& prefix = "ekf") const;
};

enum class EkfPredictStatus {
  ok,
  invalid_input,  ///< v, ω or dt not finite, or dt negative; the state is unchanged
};

enum class EkfUpdateStatus {
  accepted,
  rejected_by_gate,  ///< squared Mahalanobis distance of the innovation above EkfParams::gate
  invalid_input,     ///< z or R not finite, or HPHᵀ + R not positive definite; the state is unchanged
};

/// Extended Kalman filter on (x, y, θ): predict() with wheel odometry, update_position() with UWB
/// fixes (paper section 2.2). Never throws after construction.
class PoseEkf {
 public:
  /// Validates `params` (throws ParameterError). The filter starts at the origin with the
  /// initial standard deviations of `params`.
  explicit PoseEkf(const EkfParams& params = {});

  /// Sets the state; a non-finite pose or covariance is ignored. θ is wrapped to (−π, π].
  void initialize(const Eigen::Vector3d& pose, const Eigen::Matrix3d& covariance);
  /// Sets the state with the initial standard deviations of the parameters.
  void initialize(const Eigen::Vector3d& pose);

  /// Propagates with the odometry speeds (v [m/s], ω [rad/s]) over dt [s]: unicycle_arc_step for the
  /// mean, P ← F·P·Fᵀ + G·diag(σv², σω²)·Gᵀ for the covariance.
  /// The mean's and the covariance's arithmetic is a SIMD kernel's (the array overload's) on one filter.
  EkfPredictStatus predict(double v, double omega, double dt);

  /// predict() for many filters at once, filters[i] with speeds[i] = (v, ω) over dt: the same kernel over
  /// lanes of filters, so each ends with the bits predict(v, ω, dt) gives it alone, on every instruction set
  /// and for any split of the arrays. A filter whose input predict() would refuse is left unchanged. The
  /// filters are distinct; the spans have one size (else std::invalid_argument).
  static void predict(std::span<PoseEkf* const> filters, std::span<const Eigen::Vector2d> speeds, double dt);

  /// Fuses a position fix z [m] with covariance R [m²] (e.g. UwbFix::position and covariance), unless
  /// its squared Mahalanobis distance exceeds the gate. Joseph-form covariance update.
  EkfUpdateStatus update_position(const Eigen::Vector2d& z, const Eigen::Matrix2d& R);

  /// Re-anchors a filter that has lost the robot (a push, a long outage): the position and its
  /// covariance from a fix, the heading kept but at least as uncertain as initially, since whatever
  /// moved the robot may have turned it and a confident wrong heading makes the gate refuse every fix.
  void reanchor(const Eigen::Vector2d& z, const Eigen::Matrix2d& R);

  [[nodiscard]] const Eigen::Vector3d& pose() const noexcept { return pose_; }
  [[nodiscard]] const Eigen::Matrix3d& covariance() const noexcept { return covariance_; }
  /// Squared Mahalanobis distance of the last valid fix, accepted or not; 0 before any.
  [[nodiscard]] double last_innovation_distance() const noexcept { return last_nis_; }
  /// Valid fixes rejected by the gate in a row: a long run means the filter has lost track and the
  /// caller should re-initialize it from a UWB fix.
  [[nodiscard]] int consecutive_rejections() const noexcept { return consecutive_rejections_; }
  [[nodiscard]] const EkfParams& params() const noexcept { return params_; }

 private:
  EkfParams params_;
  Eigen::Vector3d pose_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance_;
  double last_nis_ = 0.0;
  int consecutive_rejections_ = 0;
};

}  // namespace formation
