#pragma once
// Angle helpers shared by every module (REP 103: counter-clockwise positive, wrapped to (−π, π]).

#include <cmath>
#include <numbers>

namespace formation {

/// Wraps an angle to (−π, π].
[[nodiscard]] inline double wrap_angle(double angle) {
  // Most angles are in range already, where std::remainder would return them unchanged, only slower.
  if (angle > -std::numbers::pi && angle <= std::numbers::pi) return angle;
  double wrapped = std::remainder(angle, 2.0 * std::numbers::pi);
  if (wrapped <= -std::numbers::pi) wrapped += 2.0 * std::numbers::pi;
  return wrapped;
}

/// sin(x)/x, by its series 1 − x²/6 where |x| < 1e-4 (there the quotient loses digits).
[[nodiscard]] inline double sinc(double x) { return std::abs(x) < 1e-4 ? 1.0 - x * x / 6.0 : std::sin(x) / x; }

[[nodiscard]] constexpr double deg_to_rad(double degrees) { return degrees * std::numbers::pi / 180.0; }
[[nodiscard]] constexpr double rad_to_deg(double radians) { return radians * 180.0 / std::numbers::pi; }

}  // namespace formation
