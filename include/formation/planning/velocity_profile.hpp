#pragma once
// The leader's speed along its path over time (paper eq 3–10, corrected as in docs/design.md, defect 4).

#include <string>
#include <vector>

#include "formation/core/enum_names.hpp"

namespace formation {

enum class ProfileKind {
  trapezoidal,  ///< accelerate, cruise at V_max, decelerate (eq 9–10)
  triangular,   ///< S_max < V_max²/a_max: the peak speed √(S_max·a_max) is below V_max
  time_scaled,  ///< speed lowered where the path needs it, from a tabulated speed limit over s
};

inline constexpr EnumName<ProfileKind> kProfileKindNames[]{{ProfileKind::trapezoidal, "trapezoidal"},
                                                           {ProfileKind::triangular, "triangular"},
                                                           {ProfileKind::time_scaled, "time_scaled"}};

[[nodiscard]] std::string to_string(ProfileKind kind);

/// Distance, speed and acceleration along the path at one time.
struct ProfileSample {
  double s{0.0};  ///< m
  double v{0.0};  ///< m/s
  double a{0.0};  ///< m/s²
};

/// A monotone motion along a path of known length, from rest to rest.
class MotionProfile {
 public:
  /// Trapezoidal profile, or triangular where the path is too short to reach V_max. Throws
  /// ParameterError for a non-positive or non-finite length, speed or acceleration.
  [[nodiscard]] static MotionProfile trapezoidal(double length, double max_speed, double max_accel);

  /// The fastest rest-to-rest profile under a speed limit v_limit(s) tabulated at `s_grid` (strictly
  /// increasing, from 0 to the length, at least three knots), with |a| ≤ max_accel, and in cell i
  /// (between knots i and i+1) |a| ≤ cell_accel_limit[i] when that is given (one per cell), by
  /// forward–backward integration.
  [[nodiscard]] static MotionProfile time_scaled(const std::vector<double>& s_grid,
                                                 const std::vector<double>& speed_limit, double max_accel,
                                                 const std::vector<double>& cell_accel_limit = {});

  [[nodiscard]] ProfileKind kind() const noexcept { return kind_; }
  [[nodiscard]] double length() const noexcept { return length_; }
  [[nodiscard]] double max_accel() const noexcept { return max_accel_; }
  /// t1 of eq (3): end of the acceleration phase.
  [[nodiscard]] double accel_time() const noexcept { return accel_time_; }
  /// t2 = t1 + t' (eq 6 corrected): end of the constant-speed phase.
  [[nodiscard]] double cruise_end() const noexcept { return cruise_end_; }
  /// t_max of eq (7).
  [[nodiscard]] double duration() const noexcept { return duration_; }
  [[nodiscard]] double peak_speed() const noexcept { return peak_speed_; }

  /// S(t), V(t) (eq 10) and the acceleration; t is clamped to [0, duration()].
  [[nodiscard]] ProfileSample at(double t) const;

  /// T(S) of eq (9): the time at which the path's arc length s is reached.
  [[nodiscard]] double time_at(double s) const;

 private:
  MotionProfile() = default;

  ProfileKind kind_{ProfileKind::trapezoidal};
  double length_{0.0};
  double max_speed_{0.0};
  double max_accel_{0.0};
  double accel_time_{0.0};
  double cruise_end_{0.0};
  double duration_{0.0};
  double peak_speed_{0.0};
  // time_scaled only: knots in s, the speed reached there and the time it is reached.
  std::vector<double> s_knots_;
  std::vector<double> v_knots_;
  std::vector<double> t_knots_;
};

}  // namespace formation
