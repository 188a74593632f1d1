#include "formation/localization/pose_ekf.hpp"

#include <algorithm>
#include <cmath>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"

namespace formation {

namespace {

Eigen::Matrix3d initial_covariance(const EkfParams& p) {
  return Eigen::Vector3d(p.initial_position_std * p.initial_position_std,
                         p.initial_position_std * p.initial_position_std, p.initial_heading_std * p.initial_heading_std)
      .asDiagonal();
}

}  // namespace

const std::vector<Key<EkfParams>>& EkfParams::keys() {
  using P = EkfParams;
  static const std::vector<Key<P>> keys{
      real_key<P>("speed_noise_std", "m/s", "odometry speed noise the filter assumes", kNoise, &P::speed_noise_std),
      real_key<P>("yaw_rate_noise_std", "rad/s", "odometry turn-rate noise the filter assumes", kNoise,
                  &P::yaw_rate_noise_std),
      real_key<P>("initial_position_std", "m", "how well each robot knows its start position", kStdDev,
                  &P::initial_position_std),
      real_key<P>("initial_heading_std", "rad", "how well each robot knows its start heading", kStdDev,
                  &P::initial_heading_std),
      // Up to 1e10, a gate that lets every fix through (the EKF's tests use 1e9 for that).
      real_key<P>("gate", "", "chi-square gate on a UWB fix's innovation (2 dof)", positive(1e-3, 1e10), &P::gate),
      integer_key<P>("reinit_after", "fixes (or ranges) refused in a row before re-initialising from a robust fix",
                     bounds(1.0, 1e4), &P::reinit_after),
      choice_key<P, UwbUpdate>("update", "how UWB enters the filter: one fix per round, or range by range",
                               std::span<const EnumName<UwbUpdate>>(kUwbUpdateNames), &P::update),
      real_key<P>("range_gate", "", "ranges mode: chi-square gate on one range's innovation (1 dof)",
                  positive(1e-3, 1e10), &P::range_gate),
      real_key<P>("huber_k", "", "ranges mode: normalised innovation beyond which a range is down-weighted",
                  positive(0.1, 1e3), &P::huber_k),
      real_key<P>("position_walk_std", "m/s^0.5", "position random walk on top of odometry (none: a log without it)",
                  kNoise, &P::position_walk_std),
      real_key<P>("heading_walk_std", "rad/s^0.5", "heading random walk on top of odometry", kNoise,
                  &P::heading_walk_std),
      real_key<P>("fix_window", "s", "ranges mode: age of the ranges that make a robust fix", positive(1e-3, 1e3),
                  &P::fix_window),
  };
  return keys;
}

void EkfParams::validate(const std::string& prefix) const { validate_keys(*this, prefix, keys()); }

std::string to_string(UwbUpdate update) {
  return enum_name(std::span<const EnumName<UwbUpdate>>(kUwbUpdateNames), update);
}

PoseEkf::PoseEkf(const EkfParams& params) : params_(params) {
  params_.validate("ekf");
  covariance_ = initial_covariance(params_);
}

void PoseEkf::initialize(const Eigen::Vector3d& pose, const Eigen::Matrix3d& covariance) {
  if (!pose.allFinite() || !covariance.allFinite()) return;
  pose_ = Eigen::Vector3d(pose.x(), pose.y(), wrap_angle(pose.z()));
  covariance_ = 0.5 * (covariance + covariance.transpose());
  last_nis_ = 0.0;
  consecutive_rejections_ = 0;
}

void PoseEkf::initialize(const Eigen::Vector3d& pose) { initialize(pose, initial_covariance(params_)); }

void PoseEkf::reanchor(const Eigen::Vector2d& z, const Eigen::Matrix2d& R) {
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  covariance.topLeftCorner<2, 2>() = R;
  covariance(2, 2) = std::max(covariance_(2, 2), initial_covariance(params_)(2, 2));
  initialize({z.x(), z.y(), pose_.z()}, covariance);
}

EkfUpdateStatus PoseEkf::update_position(const Eigen::Vector2d& z, const Eigen::Matrix2d& R) {
  if (!z.allFinite() || !R.allFinite()) return EkfUpdateStatus::invalid_input;
  const Eigen::Matrix2d r = 0.5 * (R + R.transpose());
  // A symmetric 2×2 matrix is positive semi-definite when its diagonal and its determinant are.
  if (r(0, 0) < 0.0 || r(1, 1) < 0.0 || r(0, 0) * r(1, 1) < r(0, 1) * r(0, 1)) return EkfUpdateStatus::invalid_input;
  const Eigen::Matrix2d innovation_cov = covariance_.topLeftCorner<2, 2>() + r;
  // S is positive definite when its first pivot and its determinant are; then S⁻¹ in closed form.
  const double det = innovation_cov(0, 0) * innovation_cov(1, 1) - innovation_cov(0, 1) * innovation_cov(0, 1);
  if (!(innovation_cov(0, 0) > 0.0) || !(det > 0.0)) return EkfUpdateStatus::invalid_input;
  Eigen::Matrix2d s_inverse;
  s_inverse << innovation_cov(1, 1), -innovation_cov(0, 1), -innovation_cov(0, 1), innovation_cov(0, 0);
  s_inverse /= det;

  const Eigen::Vector2d innovation = z - pose_.head<2>();
  const double distance = innovation.dot(s_inverse * innovation);
  if (!std::isfinite(distance)) return EkfUpdateStatus::invalid_input;
  last_nis_ = distance;
  if (distance > params_.gate) {
    ++consecutive_rejections_;
    return EkfUpdateStatus::rejected_by_gate;
  }
  consecutive_rejections_ = 0;

  // K = P Hᵀ S⁻¹ with H = [I₂ 0], so P Hᵀ is the first two columns of P.
  const Eigen::Matrix<double, 3, 2> gain = covariance_.leftCols<2>() * s_inverse;
  pose_ += gain * innovation;
  pose_.z() = wrap_angle(pose_.z());
  Eigen::Matrix3d i_kh = Eigen::Matrix3d::Identity();
  i_kh.leftCols<2>() -= gain;
  // Joseph form keeps P symmetric positive semi-definite even with rounding in the gain.
  const Eigen::Matrix3d updated = i_kh * covariance_ * i_kh.transpose() + gain * r * gain.transpose();
  covariance_ = 0.5 * (updated + updated.transpose());
  return EkfUpdateStatus::accepted;
}

}  // namespace formation
