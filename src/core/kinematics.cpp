#include "formation/core/kinematics.hpp"

#include <cmath>

namespace formation {

WheelSpeeds wheel_speeds(double v, double omega, double wheel_base) {
  return {v - 0.5 * omega * wheel_base, v + 0.5 * omega * wheel_base};
}

Eigen::Vector2d body_velocity(const WheelSpeeds& wheels, double wheel_base) {
  return {0.5 * (wheels.left + wheels.right), (wheels.right - wheels.left) / wheel_base};
}

Eigen::Vector2d body_velocity_variance(double wheel_noise_std, double wheel_base) {
  const double variance = wheel_noise_std * wheel_noise_std;
  return {0.5 * variance, 2.0 * variance / (wheel_base * wheel_base)};
}

PaperVelocity paper_wheel_speeds(double v, double curvature, double wheel_base) {
  const double omega = v * std::abs(curvature);
  return {v, omega, v - 0.5 * omega * wheel_base, v + 0.5 * omega * wheel_base};
}

double circumcircle_curvature(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  // 1/R = 4·area/(|ab|·|bc|·|ca|) = 2·|ab × ac| / (|ab|·|bc|·|ca|).
  const Eigen::Vector2d ab = b - a;
  const Eigen::Vector2d ac = c - a;
  const double twice_area = std::abs(ab.x() * ac.y() - ab.y() * ac.x());
  const double product = ab.norm() * (c - b).norm() * ac.norm();
  if (product == 0.0) return 0.0;
  return 2.0 * twice_area / product;
}

}  // namespace formation
