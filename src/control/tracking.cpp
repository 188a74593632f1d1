#include "formation/control/tracking.hpp"

#include <algorithm>
#include <cmath>

#include "formation/core/angles.hpp"
#include "formation/core/kinematics.hpp"
#include "formation/core/validation.hpp"

namespace formation {

void TrackingGains::validate(const std::string& prefix) const {
  require_non_negative(join_key(prefix, "k_x"), k_x);
  require_non_negative(join_key(prefix, "k_y"), k_y);
  require_non_negative(join_key(prefix, "k_theta"), k_theta);
  // The ranges of the scenario file's key table (src/io/scenario_file.cpp).
  require_in_range(join_key(prefix, "k_x"), k_x, 0.0, 1e4);
  require_in_range(join_key(prefix, "k_y"), k_y, 0.0, 1e4);
  require_in_range(join_key(prefix, "k_theta"), k_theta, 0.0, 1e4);
}

TrackingError tracking_error(const Pose2& reference, const Pose2& estimate) {
  const double dx = reference.x - estimate.x;
  const double dy = reference.y - estimate.y;
  const double c = std::cos(estimate.heading);
  const double s = std::sin(estimate.heading);
  return {c * dx + s * dy, -s * dx + c * dy, wrap_angle(reference.heading - estimate.heading)};
}

VelocityCommand kanayama_control(const ReferenceState& reference, const Pose2& estimate, const TrackingGains& gains) {
  const TrackingError e = tracking_error({reference.x, reference.y, reference.heading}, estimate);
  return {reference.v * std::cos(e.heading) + gains.k_x * e.along,
          reference.omega + reference.v * (gains.k_y * e.cross + gains.k_theta * std::sin(e.heading))};
}

VelocityCommand limit_wheel_speeds(const VelocityCommand& command, double wheel_base, double max_wheel_speed) {
  const WheelSpeeds wheels = wheel_speeds(command.v, command.omega, wheel_base);
  const double fastest = std::max(std::abs(wheels.left), std::abs(wheels.right));
  if (!(fastest > max_wheel_speed)) return command;
  const double scale = max_wheel_speed / fastest;
  return {command.v * scale, command.omega * scale};
}

}  // namespace formation
