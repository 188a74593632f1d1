#pragma once
// The leader's trajectory: the path travelled under the velocity profile (paper section 2.3).

#include <Eigen/Core>
#include <vector>

#include "formation/core/kinematics.hpp"
#include "formation/planning/arc_length.hpp"
#include "formation/planning/velocity_profile.hpp"

namespace formation {

/// The motion of a robot's frame at one time: enough to move a rigidly attached offset with it. The same
/// struct also holds a frame's geometry along the leader's arc length s, with every rate per metre of s
/// instead of per second (see at_speed).
struct FrameMotion {
  Eigen::Vector2d position{Eigen::Vector2d::Zero()};      ///< m
  Eigen::Vector2d velocity{Eigen::Vector2d::Zero()};      ///< m/s
  Eigen::Vector2d acceleration{Eigen::Vector2d::Zero()};  ///< m/s²
  double heading{0.0};                                    ///< rad
  double omega{0.0};                                      ///< rad/s
  double alpha{0.0};                                      ///< rad/s²
};

/// A robot's exact reference at one time.
struct ReferenceState {
  double t{0.0};          ///< s
  double x{0.0};          ///< m
  double y{0.0};          ///< m
  double heading{0.0};    ///< rad, (−π, π]
  double v{0.0};          ///< m/s, negative when the robot would have to reverse
  double omega{0.0};      ///< rad/s
  double curvature{0.0};  ///< 1/m, signed: positive turns left
  double v_left{0.0};     ///< m/s
  double v_right{0.0};    ///< m/s
  double accel{0.0};      ///< dv/dt, m/s²
};

/// The motion in time of a frame given along the leader's arc length s (velocity dp/ds, acceleration
/// d²p/ds², omega dθ/ds, alpha d²θ/ds²) while the leader moves at v = ds/dt with a = dv/dt:
/// ṗ = v·p', p̈ = a·p' + v²·p'', ω = v·θ', α = a·θ' + v²·θ''.
[[nodiscard]] FrameMotion at_speed(const FrameMotion& geometry, double v, double a);

/// The sample times 0, dt, 2·dt, … with the last one exactly at `duration`, each computed when asked for:
/// a plan's or a run's clock costs no memory however long it lasts.
class TimeGrid {
 public:
  TimeGrid() = default;
  /// Throws ParameterError for a negative duration or a dt that is not positive.
  TimeGrid(double duration, double dt);

  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  [[nodiscard]] double dt() const noexcept { return dt_; }
  /// Time k (k < size()): k·dt, and exactly `duration` for the last.
  [[nodiscard]] double operator[](std::size_t k) const noexcept {
    return k + 1 == size_ ? duration_ : static_cast<double>(k) * dt_;
  }
  [[nodiscard]] double back() const noexcept { return duration_; }

 private:
  double duration_{0.0};
  double dt_{1.0};
  std::size_t size_{0};
};

/// Every time of TimeGrid(duration, dt), as a list.
[[nodiscard]] std::vector<double> sample_times(double duration, double dt);

/// The leader moving along its path with its profile.
struct LeaderSample;

class LeaderTrajectory {
 public:
  LeaderTrajectory(ArcLengthTable arc, MotionProfile profile, double wheel_base);

  [[nodiscard]] const ArcLengthTable& arc() const noexcept { return arc_; }
  [[nodiscard]] const MotionProfile& profile() const noexcept { return profile_; }
  [[nodiscard]] double duration() const noexcept { return profile_.duration(); }

  /// Position, heading (exact tangent through atan2), v = V(t), ω = v·κ and their rates at time t.
  [[nodiscard]] FrameMotion motion_at(double t) const;
  /// The path's frame at arc length s: position, unit tangent, κ·normal, heading, κ and dκ/ds. Beyond
  /// [0, length] the end segments continue as the same polynomials.
  [[nodiscard]] FrameMotion geometry_at(double s) const;
  [[nodiscard]] ReferenceState state_at(double t) const;
  /// state_at(t) and geometry_at(profile().at(t).s) at once, the path evaluated once for both.
  [[nodiscard]] LeaderSample sample_at(double t) const;
  /// The same with the arc-length inversion warm-started by `cursor` (times mostly in order): within
  /// 1e-12 m of sample_at's arc length (ArcLengthCursor).
  [[nodiscard]] LeaderSample sample_at(double t, ArcLengthCursor& cursor) const;
  /// The paper's eq (10)–(14) at time t.
  [[nodiscard]] PaperVelocity paper_at(double t) const;

 private:
  struct Kinematics {
    ProfileSample sample;
    PathPoint point;
    double curvature;
  };
  [[nodiscard]] Kinematics kinematics_at(double t) const;
  [[nodiscard]] Kinematics kinematics_of(const ProfileSample& sample, double u) const;
  [[nodiscard]] LeaderSample sample_of(double t, const Kinematics& k) const;
  [[nodiscard]] ReferenceState state_of(double t, const Kinematics& k) const;
  [[nodiscard]] static FrameMotion geometry_of(const PathPoint& point);

  ArcLengthTable arc_;
  MotionProfile profile_;
  double wheel_base_;
};

/// The leader at one time: its profile, its reference and its frame's geometry along s.
struct LeaderSample {
  ProfileSample profile;
  ReferenceState state;
  FrameMotion geometry;
};

}  // namespace formation
