#pragma once
// Pure pursuit and Nav2's Regulated Pure Pursuit (Macenski et al., "Regulated Pure Pursuit for Robot Path
// Tracking", Autonomous Robots 2023) on a robot's own timed reference: the look-ahead point on the
// reference path, the arc to it, and a speed that keeps the robot on schedule. Free pure functions, so
// that tests and Python call the law exactly as the robots do.

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "formation/core/enum_names.hpp"
#include "formation/core/kinematics.hpp"
#include "formation/core/parameters.hpp"

namespace formation {

/// The closed loop's tracking law (control.law).
enum class TrackingLaw {
  kanayama,                ///< Kanayama's feedback on the pose error (tracking.hpp)
  pure_pursuit,            ///< the arc to a look-ahead point a fixed distance away, speed on schedule
  regulated_pure_pursuit,  ///< Nav2's RPP: look-ahead from speed, speed regulated by curvature and the goal
};

[[nodiscard]] std::string to_string(TrackingLaw law);

inline constexpr EnumName<TrackingLaw> kTrackingLawNames[]{
    {TrackingLaw::kanayama, "kanayama"},
    {TrackingLaw::pure_pursuit, "pure_pursuit"},
    {TrackingLaw::regulated_pure_pursuit, "regulated_pure_pursuit"}};

inline constexpr EnumName<bool> kFlagNames[]{{false, "false"}, {true, "true"}};

/// The pursuit laws' keys (control.pursuit.*), named as Nav2's RPP parameters. Nav2's defaults are for
/// 0.5 m/s robots; these robots cruise at 1 m/s, so Nav2's distances and speeds are doubled (its times
/// and angles kept), which keeps the same look-ahead in seconds of travel.
struct PursuitParams {
  double lookahead_dist{1.2};                       ///< m, pure_pursuit's fixed look-ahead (Nav2: 0.6)
  double lookahead_time{1.5};                       ///< s, regulated: look-ahead = speed × this, clamped (Nav2: 1.5)
  double min_lookahead_dist{0.6};                   ///< m (Nav2: 0.3)
  double max_lookahead_dist{1.8};                   ///< m (Nav2: 0.9)
  double regulated_linear_scaling_min_radius{1.8};  ///< m, below it speed scales with the radius (Nav2: 0.9)
  double regulated_linear_scaling_min_speed{0.5};   ///< m/s, the curvature scaling's floor (Nav2: 0.25)
  double approach_velocity_scaling_dist{1.2};       ///< m of path left to the goal where slowing starts (Nav2: 0.6)
  double min_approach_linear_velocity{0.1};         ///< m/s, the approach scaling's floor (Nav2: 0.05)
  bool use_rotate_to_heading{true};                 ///< regulated: turn in place toward a point far off the heading
  double rotate_to_heading_min_angle{0.785};        ///< rad, above it the robot turns in place (Nav2: 0.785)
  double rotate_to_heading_angular_vel{1.8};        ///< rad/s, the in-place turn rate (Nav2: 1.8)
  /// m, at the reference's end the robot stops within it. Nav2's goal checker takes 0.25 m; a formation's
  /// robots must end in place, as Kanayama brings them (the summary's recovery tolerance is 5 cm).
  double goal_dist_tol{0.05};
  /// 1/s, along-track timing: the speed is the reference's plus this times how far (m, along the path)
  /// the robot is behind its reference point. Not Nav2's: a formation needs every robot on schedule.
  double along_track_gain{1.0};

  static const std::vector<Key<PursuitParams>>& keys();
  /// Throws ParameterError naming the key; min_lookahead_dist must not exceed max_lookahead_dist.
  void validate(const std::string& prefix = "control.pursuit") const;
};

/// The curvature (1/m, positive to the left) of the arc from the robot through `point`, given in the
/// robot's frame (x ahead, y left): 2·y/(x² + y²). A point at (L·cos α, L·sin α) gives 2·sin α/L; the
/// robot's own position gives 0.
[[nodiscard]] double pursuit_curvature(const Eigen::Vector2d& point);

/// Nav2's velocity-scaled look-ahead: |speed|·lookahead_time within [min_lookahead_dist, max_lookahead_dist].
[[nodiscard]] double lookahead_distance(double speed, const PursuitParams& params);

/// Nav2's curvature regulation: on an arc tighter than `min_radius` the speed scales by radius/min_radius,
/// but not below `min_speed`; never above `speed`, and `speed` itself at and above `min_radius`.
[[nodiscard]] double curvature_regulated_speed(double speed, double curvature, double min_radius, double min_speed);

/// Nav2's approach scaling, used within approach_velocity_scaling_dist of the goal: the speed scales by
/// distance/scaling_dist, but not below `min_speed`, and never above `speed`.
[[nodiscard]] double approach_scaled_speed(double speed, double distance_to_goal, double scaling_dist,
                                           double min_speed);

/// Rotate to heading: when `angle` (rad, of the look-ahead point from the heading) is larger in magnitude
/// than rotate_to_heading_min_angle and the feature is on, the in-place turn (v = 0, ω toward it at
/// rotate_to_heading_angular_vel); otherwise nothing.
[[nodiscard]] std::optional<VelocityCommand> rotate_to_heading(double angle, const PursuitParams& params);

/// The point of a polyline nearest to a position: on segment [index, index + 1] at `fraction`.
struct PathProjection {
  std::size_t index{0};
  double fraction{0.0};
  Eigen::Vector2d point{Eigen::Vector2d::Zero()};
};

/// The nearest point of `path` (at least one point) to `position`; the first of equally near ones.
[[nodiscard]] PathProjection closest_point(std::span<const Eigen::Vector2d> path, const Eigen::Vector2d& position);

/// Signed length along `path` from `from` to vertex `to`: positive when `to` lies further along.
[[nodiscard]] double along_path(std::span<const Eigen::Vector2d> path, const PathProjection& from, std::size_t to);

/// Length along `path` from `from` to its last point.
[[nodiscard]] double remaining_length(std::span<const Eigen::Vector2d> path, const PathProjection& from);

/// Nav2's look-ahead point: going along `path` from `from`, the first point at distance `distance` from
/// `position` (a segment crossing the circle, interpolated); the path's last point when none is that far.
[[nodiscard]] Eigen::Vector2d lookahead_point(std::span<const Eigen::Vector2d> path, const PathProjection& from,
                                              const Eigen::Vector2d& position, double distance);

/// What a pursuit law sees at one step: its reference path around now, in time order, and its schedule.
struct PursuitInput {
  std::span<const Eigen::Vector2d> path;  ///< the reference's positions over a window around now
  std::size_t now{0};                     ///< the index of the reference point at the current time
  double reference_speed{0.0};            ///< m/s, the reference's speed now (the schedule)
  double speed{0.0};                      ///< m/s, the robot's current speed (for the look-ahead from speed)
  bool ends_at_goal{false};               ///< the path's last point is where the reference ends
  bool reference_ended{false};            ///< the reference is at rest at its end (the plan is over)
};

struct PursuitOutput {
  VelocityCommand command;
  Eigen::Vector2d lookahead{Eigen::Vector2d::Zero()};  ///< m, the look-ahead point (world frame)
  double along_error{0.0};                             ///< m along the path, positive when behind schedule
  bool rotating{false};                                ///< rotate to heading is turning the robot in place
};

/// One step of `law` (pure_pursuit or regulated_pure_pursuit): the robot at `pose` pursues the point
/// `lookahead_dist` (pure) or lookahead_distance(speed) (regulated) along `input.path` beyond its nearest
/// point, at v = max(0, reference_speed + along_track_gain·along_error) (regulated: curvature and
/// approach scaling, rotate to heading), ω = v·pursuit_curvature. At rest within goal_dist_tol of the end
/// once the reference has ended. `input.path` must hold at least one point. Never throws.
[[nodiscard]] PursuitOutput pursuit_control(TrackingLaw law, const PursuitParams& params, const Pose2& pose,
                                            const PursuitInput& input);

}  // namespace formation
