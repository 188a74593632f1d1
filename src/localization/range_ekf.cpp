#include "formation/localization/range_ekf.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <limits>

#include "formation/core/angles.hpp"
#include "formation/core/kinematics.hpp"

namespace formation {

double huber_weight(double normalized_residual, double k) {
  const double magnitude = std::abs(normalized_residual);
  return magnitude <= k ? 1.0 : k / magnitude;
}

RangeEkf::RangeEkf(const EkfParams& params, std::size_t biases, double bias_prior_std, double bias_walk_std)
    : params_(params), bias_walk_var_(bias_walk_std * bias_walk_std) {
  params_.validate("ekf");
  const auto n = static_cast<Eigen::Index>(3 + biases);
  state_ = Eigen::VectorXd::Zero(n);
  covariance_ = Eigen::MatrixXd::Zero(n, n);
  covariance_(0, 0) = covariance_(1, 1) = params_.initial_position_std * params_.initial_position_std;
  covariance_(2, 2) = params_.initial_heading_std * params_.initial_heading_std;
  for (Eigen::Index i = 3; i < n; ++i) covariance_(i, i) = bias_prior_std * bias_prior_std;
  ph_ = Eigen::VectorXd::Zero(n);
}

double RangeEkf::bias_std(std::size_t i) const {
  const auto k = static_cast<Eigen::Index>(3 + i);
  return std::sqrt(std::max(covariance_(k, k), 0.0));
}

void RangeEkf::initialize(const Eigen::Vector3d& pose, const Eigen::Matrix3d& covariance) {
  if (!pose.allFinite() || !covariance.allFinite()) return;
  state_.head<3>() = Eigen::Vector3d(pose.x(), pose.y(), wrap_angle(pose.z()));
  covariance_.topRows<3>().setZero();
  covariance_.leftCols<3>().setZero();
  covariance_.topLeftCorner<3, 3>() = 0.5 * (covariance + covariance.transpose());
  consecutive_rejections_ = 0;
}

EkfPredictStatus RangeEkf::predict(double v, double omega, double dt) {
  if (!std::isfinite(v) || !std::isfinite(omega) || !std::isfinite(dt) || dt < 0.0) {
    return EkfPredictStatus::invalid_input;
  }
  const ArcStep step = unicycle_arc_step(state_.head<3>(), v, omega, dt);
  // P ← F P Fᵀ with F the identity outside the pose block: only the pose rows and columns change.
  const Eigen::MatrixXd rows = step.F * covariance_.topRows<3>();
  covariance_.topRows<3>() = rows;
  const Eigen::MatrixXd cols = covariance_.leftCols<3>() * step.F.transpose();
  covariance_.leftCols<3>() = cols;
  const Eigen::Vector2d odometry_variance(params_.speed_noise_std * params_.speed_noise_std,
                                          params_.yaw_rate_noise_std * params_.yaw_rate_noise_std);
  covariance_.topLeftCorner<3, 3>() += step.G * odometry_variance.asDiagonal() * step.G.transpose();
  const double position_walk = params_.position_walk_std * params_.position_walk_std * dt;
  covariance_(0, 0) += position_walk;
  covariance_(1, 1) += position_walk;
  covariance_(2, 2) += params_.heading_walk_std * params_.heading_walk_std * dt;
  for (Eigen::Index i = 3; i < state_.size(); ++i) covariance_(i, i) += bias_walk_var_ * dt;
  state_.head<3>() = step.pose;
  return EkfPredictStatus::ok;
}

RangeUpdateResult RangeEkf::update_range(const RangeModel& range) {
  RangeUpdateResult result;
  if (!std::isfinite(range.range) || !(range.sigma > 0.0) || !std::isfinite(range.sigma) || !range.tag.allFinite() ||
      !range.anchor.allFinite() || range.bias < -1 || range.bias >= static_cast<int>(biases())) {
    return result;
  }
  const double c = std::cos(state_(2));
  const double s = std::sin(state_(2));
  const Eigen::Vector2d lever(c * range.tag.x() - s * range.tag.y(), s * range.tag.x() + c * range.tag.y());
  const Eigen::Vector2d d = state_.head<2>() + lever - range.anchor.head<2>();
  const double dz = range.tag.z() - range.anchor.z();
  const double predicted_distance = std::hypot(d.x(), d.y(), dz);
  if (!(predicted_distance > 1e-9)) return result;
  // H = [dᵀ/ρ, dᵀ·∂(R t)/∂θ / ρ, 0 …, 1 at the bias]: sparse, so P Hᵀ is a sum of at most four columns.
  const double hx = d.x() / predicted_distance;
  const double hy = d.y() / predicted_distance;
  const double ht = (d.x() * -lever.y() + d.y() * lever.x()) / predicted_distance;
  const Eigen::Index b = range.bias < 0 ? -1 : 3 + range.bias;
  ph_ = hx * covariance_.col(0) + hy * covariance_.col(1) + ht * covariance_.col(2);
  if (b >= 0) ph_ += covariance_.col(b);
  const double hph = hx * ph_(0) + hy * ph_(1) + ht * ph_(2) + (b >= 0 ? ph_(b) : 0.0);
  const double variance = range.sigma * range.sigma;
  const double innovation_variance = hph + variance;
  const double bias = b >= 0 ? state_(b) : 0.0;
  result.residual = range.range - (predicted_distance + bias);
  if (!(innovation_variance > 0.0) || !std::isfinite(innovation_variance) || !std::isfinite(result.residual)) {
    result.residual = 0.0;
    return result;
  }
  result.normalized = result.residual / std::sqrt(innovation_variance);
  if (result.normalized * result.normalized > params_.range_gate) {
    ++consecutive_rejections_;
    result.status = RangeUpdateStatus::rejected_by_gate;
    return result;
  }
  consecutive_rejections_ = 0;
  const double weight = huber_weight(result.normalized, params_.huber_k);
  result.status = weight < 1.0 ? RangeUpdateStatus::downweighted : RangeUpdateStatus::accepted;
  const double weighted_variance = hph + variance / weight;
  state_ += (result.residual / weighted_variance) * ph_;
  state_(2) = wrap_angle(state_(2));
  // P ← P − P Hᵀ H P / s: exactly symmetric, and cheap for one scalar measurement.
  covariance_.noalias() -= (ph_ / weighted_variance) * ph_.transpose();
  return result;
}

double RangeEkf::position_distance(const Eigen::Vector2d& z, const Eigen::Matrix2d& R) const {
  const Eigen::Matrix2d innovation_cov = covariance_.topLeftCorner<2, 2>() + 0.5 * (R + R.transpose());
  const Eigen::LLT<Eigen::Matrix2d> llt(innovation_cov);
  const Eigen::Vector2d innovation = z - state_.head<2>();
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  return innovation.dot(llt.solve(innovation));
}

EkfUpdateStatus RangeEkf::update_position(const Eigen::Vector2d& z, const Eigen::Matrix2d& R) {
  if (!z.allFinite() || !R.allFinite()) return EkfUpdateStatus::invalid_input;
  const Eigen::Matrix2d r = 0.5 * (R + R.transpose());
  const Eigen::Matrix2d innovation_cov = covariance_.topLeftCorner<2, 2>() + r;
  const Eigen::LLT<Eigen::Matrix2d> llt(innovation_cov);
  if (llt.info() != Eigen::Success) return EkfUpdateStatus::invalid_input;
  const Eigen::MatrixXd gain = llt.solve(covariance_.leftCols<2>().transpose()).transpose();
  state_ += gain * (z - state_.head<2>());
  state_(2) = wrap_angle(state_(2));
  const Eigen::MatrixXd updated = covariance_ - gain * covariance_.topRows<2>();
  covariance_ = 0.5 * (updated + updated.transpose());
  consecutive_rejections_ = 0;
  return EkfUpdateStatus::accepted;
}

void RangeEkf::reanchor(const Eigen::Vector2d& z, const Eigen::Matrix2d& R) {
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  covariance.topLeftCorner<2, 2>() = R;
  covariance(2, 2) = std::max(covariance_(2, 2), params_.initial_heading_std * params_.initial_heading_std);
  initialize({z.x(), z.y(), state_(2)}, covariance);
}

}  // namespace formation
