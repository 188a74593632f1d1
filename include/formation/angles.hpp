#pragma once
// Angle helpers shared by every module (REP 103: counter-clockwise positive, wrapped to (−π, π]).

#include <cmath>
#include <numbers>

namespace formation {

/// Wraps an angle to (−π, π].
[[nodiscard]] inline double wrap_angle(double angle) {
  double wrapped = std::remainder(angle, 2.0 * std::numbers::pi);
  if (wrapped <= -std::numbers::pi) wrapped += 2.0 * std::numbers::pi;
  return wrapped;
}

[[nodiscard]] constexpr double deg_to_rad(double degrees) { return degrees * std::numbers::pi / 180.0; }
[[nodiscard]] constexpr double rad_to_deg(double radians) { return radians * 180.0 / std::numbers::pi; }

}  // namespace formation
