#include "formation/control/tracking.hpp"

#include <algorithm>
#include <cmath>

#include "formation/core/kinematics.hpp"
#include "formation/core/validation.hpp"

namespace formation {

const std::vector<Key<TrackingGains>>& TrackingGains::keys() {
  using P = TrackingGains;
  static const std::vector<Key<P>> keys{
      real_key<P>("k_x", "1/s", "Kanayama along-track gain", kGain, &P::k_x),
      real_key<P>("k_y", "1/m^2", "Kanayama cross-track gain", kGain, &P::k_y),
      real_key<P>("k_theta", "1/m", "Kanayama heading gain", kGain, &P::k_theta),
  };
  return keys;
}

void TrackingGains::validate(const std::string& prefix) const { validate_keys(*this, prefix, keys()); }

// tracking_error and kanayama_control are the data-parallel kernels on one robot (tracking_kernel.cpp).

VelocityCommand limit_wheel_speeds(const VelocityCommand& command, double wheel_base, double max_wheel_speed) {
  const WheelSpeeds wheels = wheel_speeds(command.v, command.omega, wheel_base);
  const double fastest = std::max(std::abs(wheels.left), std::abs(wheels.right));
  if (!(fastest > max_wheel_speed)) return command;
  const double scale = max_wheel_speed / fastest;
  return {command.v * scale, command.omega * scale};
}

}  // namespace formation
