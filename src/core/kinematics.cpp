#include "formation/core/kinematics.hpp"

#include <cmath>

#include "formation/core/angles.hpp"

namespace formation {

namespace {

// Below this half-angle the derivative of sin(u)/u comes from its series, as sinc() does for the value:
// the closed forms lose every digit to cancellation as u → 0, the series' truncation error is O(u⁴) ≈ 1e-16.
constexpr double kSeriesHalfAngle = 1e-4;

}  // namespace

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

ArcStep unicycle_arc_step(const Eigen::Vector3d& pose, double v, double omega, double dt) {
  const double u = 0.5 * omega * dt;  // half the turned angle
  const double sinc_u = sinc(u);
  const double dsinc_du =
      std::abs(u) < kSeriesHalfAngle ? -u / 3.0 + u * u * u / 30.0 : (u * std::cos(u) - std::sin(u)) / (u * u);
  const double mid_heading = pose.z() + u;
  const double c = std::cos(mid_heading);
  const double s = std::sin(mid_heading);
  const double chord = v * dt * sinc_u;
  const double dx = chord * c;
  const double dy = chord * s;

  ArcStep step;
  step.pose = Eigen::Vector3d(pose.x() + dx, pose.y() + dy, wrap_angle(pose.z() + omega * dt));
  step.F << 1.0, 0.0, -dy,  //
      0.0, 1.0, dx,         //
      0.0, 0.0, 1.0;
  // ∂u/∂ω = dt/2 moves both the chord length (through sinc_u) and its direction (through θ + u).
  const double dchord_domega = v * dt * dsinc_du * 0.5 * dt;
  step.G << dt * sinc_u * c, dchord_domega * c - dy * 0.5 * dt,  //
      dt * sinc_u * s, dchord_domega * s + dx * 0.5 * dt,        //
      0.0, dt;
  return step;
}

}  // namespace formation
