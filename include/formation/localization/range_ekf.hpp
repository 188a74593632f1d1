#pragma once
// The tightly coupled pose filter: every UWB range is fused on its own, as it arrives, so that ranges
// measured one anchor at a time (round-robin two-way ranging) are used without waiting for a round,
// and a range bias per tag and anchor can be part of the state (Hol et al. 2009, "Tightly coupled UWB/IMU
// pose estimation"; the Huber weights as in Karlgaard 2011, "Robust adaptive estimation ...").

#include <Eigen/Core>

#include <cstddef>

#include "formation/localization/pose_ekf.hpp"

namespace formation {

/// Huber's weight of a residual normalised by its standard deviation: 1 within ±k, k/|e| beyond.
/// Fusing with variance σ²/w is one step of iteratively reweighted least squares on Huber's loss.
[[nodiscard]] double huber_weight(double normalized_residual, double k);

/// One range and its model: ‖p + R(θ)·tag_xy − anchor_xy, tag_z − anchor_z‖ + bias.
struct RangeModel {
  Eigen::Vector3d tag = Eigen::Vector3d::Zero();     ///< [m] body frame (x forward), z the height above the floor
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();  ///< [m] world frame
  int bias = -1;                                     ///< the bias state of this tag and anchor; −1 for none
  double range = 0.0;                                ///< [m] measured
  double sigma = 0.1;                                ///< [m] standard deviation of the range noise
};

enum class RangeUpdateStatus {
  accepted,          ///< within ±huber_k standard deviations: the plain Gaussian update
  downweighted,      ///< beyond ±huber_k: fused with its variance inflated by |e|/k
  rejected_by_gate,  ///< squared normalised innovation above EkfParams::range_gate; the state is unchanged
  invalid_input,     ///< a non-finite range, σ ≤ 0, an unknown bias index or a tag on the anchor
};

struct RangeUpdateResult {
  RangeUpdateStatus status = RangeUpdateStatus::invalid_input;
  double residual = 0.0;    ///< [m] measured − predicted range (bias included), before the update
  double normalized = 0.0;  ///< residual / √(H P Hᵀ + σ²)
};

/// EKF on (x, y, θ, b₀, …, b_{m−1}): the pose as PoseEkf's, the range biases as random walks with a
/// prior. Never throws after construction; every per-step call leaves a finite state.
class RangeEkf {
 public:
  /// Validates `params` (throws ParameterError). `biases` states start at 0 with σ = bias_prior_std
  /// and walk by bias_walk_std [m/√s]. The pose starts at the origin with the initial σ of `params`.
  RangeEkf(const EkfParams& params, std::size_t biases, double bias_prior_std, double bias_walk_std);

  /// Sets the pose and its covariance, the biases kept and uncorrelated with it; non-finite input is ignored.
  void initialize(const Eigen::Vector3d& pose, const Eigen::Matrix3d& covariance);

  /// PoseEkf::predict's propagation, plus the random walks of the position, the heading and the biases.
  EkfPredictStatus predict(double v, double omega, double dt);

  /// Fuses one range with Huber's weight, unless the gate refuses it.
  RangeUpdateResult update_range(const RangeModel& range);

  /// Fuses a position fix [m] with covariance R [m²] (no gate): how the filter takes its first fix.
  EkfUpdateStatus update_position(const Eigen::Vector2d& z, const Eigen::Matrix2d& R);
  /// Squared Mahalanobis distance of a fix from the current position.
  [[nodiscard]] double position_distance(const Eigen::Vector2d& z, const Eigen::Matrix2d& R) const;

  /// PoseEkf::reanchor: the position from a fix, the heading kept but at least as uncertain as initially.
  void reanchor(const Eigen::Vector2d& z, const Eigen::Matrix2d& R);

  [[nodiscard]] Eigen::Vector3d pose() const { return state_.head<3>(); }
  [[nodiscard]] Eigen::Matrix3d covariance() const { return covariance_.topLeftCorner<3, 3>(); }
  [[nodiscard]] double bias(std::size_t i) const { return state_(3 + static_cast<Eigen::Index>(i)); }
  [[nodiscard]] double bias_std(std::size_t i) const;
  /// (x, y, θ, b₀, …) and its covariance.
  [[nodiscard]] const Eigen::VectorXd& full_state() const noexcept { return state_; }
  [[nodiscard]] const Eigen::MatrixXd& full_covariance() const noexcept { return covariance_; }
  [[nodiscard]] std::size_t biases() const noexcept { return static_cast<std::size_t>(state_.size() - 3); }
  /// Ranges refused by the gate in a row.
  [[nodiscard]] int consecutive_rejections() const noexcept { return consecutive_rejections_; }
  [[nodiscard]] const EkfParams& params() const noexcept { return params_; }

 private:
  EkfParams params_;
  double bias_walk_var_;
  Eigen::VectorXd state_;
  Eigen::MatrixXd covariance_;
  Eigen::VectorXd ph_;  // scratch: P Hᵀ
  int consecutive_rejections_ = 0;
};

}  // namespace formation
