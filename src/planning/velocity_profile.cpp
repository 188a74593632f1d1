#include "formation/planning/velocity_profile.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "formation/core/validation.hpp"

namespace formation {

std::string to_string(ProfileKind kind) { return enum_name<ProfileKind>(kProfileKindNames, kind); }

MotionProfile MotionProfile::trapezoidal(double length, double max_speed, double max_accel) {
  require_positive("path length", length);
  require_positive("MotionProfile max_speed", max_speed);
  require_positive("MotionProfile max_accel", max_accel);
  MotionProfile profile;
  profile.length_ = length;
  profile.max_speed_ = max_speed;
  profile.max_accel_ = max_accel;
  const double accel_distance = 0.5 * max_speed * max_speed / max_accel;  // A of eq (5)
  if (length >= 2.0 * accel_distance) {
    profile.kind_ = ProfileKind::trapezoidal;
    profile.peak_speed_ = max_speed;
    profile.accel_time_ = max_speed / max_accel;                             // eq (3)
    const double cruise_time = (length - 2.0 * accel_distance) / max_speed;  // t' of eq (6), corrected
    profile.cruise_end_ = profile.accel_time_ + cruise_time;
  } else {
    profile.kind_ = ProfileKind::triangular;
    profile.peak_speed_ = std::sqrt(length * max_accel);
    profile.accel_time_ = profile.peak_speed_ / max_accel;
    profile.cruise_end_ = profile.accel_time_;
  }
  profile.duration_ = profile.cruise_end_ + profile.accel_time_;  // eq (7)
  return profile;
}

MotionProfile MotionProfile::time_scaled(const std::vector<double>& s_grid, const std::vector<double>& speed_limit,
                                         double max_accel, const std::vector<double>& cell_accel_limit) {
  require_positive("MotionProfile max_accel", max_accel);
  // Rest to rest at constant acceleration per cell needs an interior knot: with two knots both speeds
  // are 0 and the profile would never move.
  if (s_grid.size() < 3 || s_grid.size() != speed_limit.size()) {
    throw std::invalid_argument("time_scaled profile: need at least three knots and one speed limit per knot");
  }
  if (s_grid.front() != 0.0) throw std::invalid_argument("time_scaled profile: s_grid must start at 0");
  for (std::size_t i = 1; i < s_grid.size(); ++i) {
    if (!(s_grid[i] > s_grid[i - 1])) throw std::invalid_argument("time_scaled profile: s_grid must increase");
  }
  for (std::size_t i = 0; i < speed_limit.size(); ++i) {
    require_positive("speed limit at s=" + format_value(s_grid[i]), speed_limit[i]);
  }
  const std::size_t n = s_grid.size();
  if (!cell_accel_limit.empty() && cell_accel_limit.size() != n - 1) {
    throw std::invalid_argument("time_scaled profile: need one acceleration limit per cell (" + std::to_string(n - 1) +
                                "), got " + std::to_string(cell_accel_limit.size()));
  }
  std::vector<double> accel(n - 1, max_accel);
  for (std::size_t i = 0; i < cell_accel_limit.size(); ++i) {
    require_positive(
        "acceleration limit between s=" + format_value(s_grid[i]) + " and s=" + format_value(s_grid[i + 1]),
        cell_accel_limit[i]);
    accel[i] = std::min(max_accel, cell_accel_limit[i]);
  }
  std::vector<double> v(speed_limit);
  v.front() = 0.0;
  v.back() = 0.0;
  // Forward pass bounds acceleration, backward pass bounds deceleration: v² changes by at most 2·a·Δs.
  for (std::size_t i = 1; i < n; ++i) {
    v[i] = std::min(v[i], std::sqrt(v[i - 1] * v[i - 1] + 2.0 * accel[i - 1] * (s_grid[i] - s_grid[i - 1])));
  }
  for (std::size_t i = n - 1; i-- > 0;) {
    v[i] = std::min(v[i], std::sqrt(v[i + 1] * v[i + 1] + 2.0 * accel[i] * (s_grid[i + 1] - s_grid[i])));
  }
  MotionProfile profile;
  profile.kind_ = ProfileKind::time_scaled;
  profile.length_ = s_grid.back();
  profile.max_accel_ = max_accel;
  profile.s_knots_ = s_grid;
  profile.v_knots_ = v;
  profile.t_knots_.assign(n, 0.0);
  // Constant acceleration within each cell: Δt = 2·Δs/(v_i + v_{i+1}).
  for (std::size_t i = 1; i < n; ++i) {
    const double sum = v[i - 1] + v[i];
    profile.t_knots_[i] = profile.t_knots_[i - 1] + (sum > 0.0 ? 2.0 * (s_grid[i] - s_grid[i - 1]) / sum : 0.0);
  }
  profile.duration_ = profile.t_knots_.back();
  profile.peak_speed_ = *std::max_element(v.begin(), v.end());
  profile.max_speed_ = profile.peak_speed_;
  const auto first_peak = std::find(v.begin(), v.end(), profile.peak_speed_) - v.begin();
  const auto last_peak = v.rend() - std::find(v.rbegin(), v.rend(), profile.peak_speed_) - 1;
  profile.accel_time_ = profile.t_knots_[static_cast<std::size_t>(first_peak)];
  profile.cruise_end_ = profile.t_knots_[static_cast<std::size_t>(last_peak)];
  return profile;
}

ProfileSample MotionProfile::at(double t) const {
  const double time = std::clamp(t, 0.0, duration_);
  if (kind_ == ProfileKind::time_scaled) {
    const auto upper = std::upper_bound(t_knots_.begin(), t_knots_.end(), time);
    const auto i =
        std::min(static_cast<std::size_t>(std::max<std::ptrdiff_t>(1, upper - t_knots_.begin())), t_knots_.size() - 1) -
        1;
    const double dt_cell = t_knots_[i + 1] - t_knots_[i];
    const double accel = dt_cell > 0.0 ? (v_knots_[i + 1] - v_knots_[i]) / dt_cell : 0.0;
    const double tau = time - t_knots_[i];
    return {std::min(length_, s_knots_[i] + v_knots_[i] * tau + 0.5 * accel * tau * tau), v_knots_[i] + accel * tau,
            accel};
  }
  // Eq (10) for V(t); S(t) is its integral.
  const double a = max_accel_;
  if (time <= accel_time_) return {0.5 * a * time * time, a * time, a};
  const double accel_distance = 0.5 * a * accel_time_ * accel_time_;
  if (time <= cruise_end_) return {accel_distance + peak_speed_ * (time - accel_time_), peak_speed_, 0.0};
  const double remaining = duration_ - time;
  return {length_ - 0.5 * a * remaining * remaining, a * remaining, -a};
}

double MotionProfile::time_at(double s) const {
  const double distance = std::clamp(s, 0.0, length_);
  if (kind_ == ProfileKind::time_scaled) {
    const auto upper = std::upper_bound(s_knots_.begin(), s_knots_.end(), distance);
    const auto i =
        std::min(static_cast<std::size_t>(std::max<std::ptrdiff_t>(1, upper - s_knots_.begin())), s_knots_.size() - 1) -
        1;
    const double ds = distance - s_knots_[i];
    const double cell = s_knots_[i + 1] - s_knots_[i];
    // v² is linear in s within a cell of constant acceleration.
    const double v_here = std::sqrt(std::max(
        0.0, v_knots_[i] * v_knots_[i] + (v_knots_[i + 1] * v_knots_[i + 1] - v_knots_[i] * v_knots_[i]) * ds / cell));
    const double sum = v_knots_[i] + v_here;
    return t_knots_[i] + (sum > 0.0 ? 2.0 * ds / sum : 0.0);
  }
  // Eq (9), with A and S2 of eq (5) and (8) for the profile's actual peak speed.
  const double accel_distance = 0.5 * peak_speed_ * accel_time_;
  if (distance <= accel_distance) return std::sqrt(2.0 * distance / max_accel_);
  if (distance <= length_ - accel_distance) return (distance - accel_distance) / peak_speed_ + accel_time_;
  return duration_ - std::sqrt(2.0 * (length_ - distance) / max_accel_);
}

}  // namespace formation
