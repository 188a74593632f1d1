#include "formation/control/pursuit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "formation/core/validation.hpp"

namespace formation {

std::string to_string(TrackingLaw law) { return enum_name<TrackingLaw>(kTrackingLawNames, law); }

const std::vector<Key<PursuitParams>>& PursuitParams::keys() {
  using P = PursuitParams;
  constexpr Range kDistance = positive(1e-3, 1e4);
  static const std::vector<Key<P>> keys{
      real_key<P>("lookahead_dist", "m", "pure_pursuit: the look-ahead distance", kDistance, &P::lookahead_dist),
      real_key<P>("lookahead_time", "s", "regulated: look-ahead = speed x this, within the two limits below",
                  positive(1e-3, 1e3), &P::lookahead_time),
      real_key<P>("min_lookahead_dist", "m", "regulated: the shortest look-ahead", kDistance, &P::min_lookahead_dist),
      real_key<P>("max_lookahead_dist", "m", "regulated: the longest look-ahead",
                  positive(1e-3, 1e4, "at least min_lookahead_dist"), &P::max_lookahead_dist),
      real_key<P>("regulated_linear_scaling_min_radius", "m",
                  "regulated: on a tighter arc the speed scales with its radius (0: off)", bounds(0.0, 1e4),
                  &P::regulated_linear_scaling_min_radius),
      real_key<P>("regulated_linear_scaling_min_speed", "m/s", "regulated: the curvature scaling's floor",
                  bounds(0.0, 100.0), &P::regulated_linear_scaling_min_speed),
      real_key<P>("approach_velocity_scaling_dist", "m",
                  "regulated: with less path than this left to the goal the speed scales with the distance (0: off)",
                  bounds(0.0, 1e4), &P::approach_velocity_scaling_dist),
      real_key<P>("min_approach_linear_velocity", "m/s", "regulated: the approach scaling's floor", bounds(0.0, 100.0),
                  &P::min_approach_linear_velocity),
      choice_key<P, bool>("use_rotate_to_heading",
                          "regulated: turn in place toward a look-ahead point far off the heading", kFlagNames,
                          &P::use_rotate_to_heading),
      real_key<P>("rotate_to_heading_min_angle", "rad", "regulated: the angle above which the robot turns in place",
                  bounds(0.0, 3.15), &P::rotate_to_heading_min_angle),
      real_key<P>("rotate_to_heading_angular_vel", "rad/s", "regulated: the in-place turn rate", positive(1e-3, 1e3),
                  &P::rotate_to_heading_angular_vel),
      real_key<P>("goal_dist_tol", "m", "pursuit laws: at the reference's end the robot stops this near its goal",
                  bounds(0.0, 1e4), &P::goal_dist_tol),
      real_key<P>("along_track_gain", "1/s",
                  "pursuit laws: speed added per metre the robot is behind its reference point", kGain,
                  &P::along_track_gain),
  };
  return keys;
}

void PursuitParams::validate(const std::string& prefix) const {
  validate_keys(*this, prefix, keys());
  if (max_lookahead_dist < min_lookahead_dist) {
    throw ParameterError(join_key(prefix, "max_lookahead_dist"), format_value(max_lookahead_dist) +
                                                                     " m must be at least min_lookahead_dist (" +
                                                                     format_value(min_lookahead_dist) + " m)");
  }
}

double pursuit_curvature(const Eigen::Vector2d& point) {
  const double d2 = point.squaredNorm();
  return d2 > 0.0 ? 2.0 * point.y() / d2 : 0.0;
}

double lookahead_distance(double speed, const PursuitParams& params) {
  return std::clamp(std::abs(speed) * params.lookahead_time, params.min_lookahead_dist, params.max_lookahead_dist);
}

double curvature_regulated_speed(double speed, double curvature, double min_radius, double min_speed) {
  const double radius = std::abs(curvature) > 0.0 ? 1.0 / std::abs(curvature) : std::numeric_limits<double>::infinity();
  if (!(radius < min_radius)) return speed;
  return std::min(speed, std::max(speed * radius / min_radius, min_speed));
}

double approach_scaled_speed(double speed, double distance_to_goal, double scaling_dist, double min_speed) {
  if (!(scaling_dist > 0.0) || !(distance_to_goal < scaling_dist)) return speed;
  return std::min(speed, std::max(speed * distance_to_goal / scaling_dist, min_speed));
}

std::optional<VelocityCommand> rotate_to_heading(double angle, const PursuitParams& params) {
  if (!params.use_rotate_to_heading || !(std::abs(angle) > params.rotate_to_heading_min_angle)) return std::nullopt;
  return VelocityCommand{0.0, std::copysign(params.rotate_to_heading_angular_vel, angle)};
}

PathProjection closest_point(std::span<const Eigen::Vector2d> path, const Eigen::Vector2d& position) {
  PathProjection best{0, 0.0, path.front()};
  double best_d2 = (path.front() - position).squaredNorm();
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    const Eigen::Vector2d segment = path[i + 1] - path[i];
    const double length2 = segment.squaredNorm();
    const double u = length2 > 0.0 ? std::clamp((position - path[i]).dot(segment) / length2, 0.0, 1.0) : 0.0;
    const Eigen::Vector2d point = path[i] + u * segment;
    const double d2 = (point - position).squaredNorm();
    if (d2 < best_d2) {
      best = {i, u, point};
      best_d2 = d2;
    }
  }
  return best;
}

double along_path(std::span<const Eigen::Vector2d> path, const PathProjection& from, std::size_t to) {
  if (path.size() < 2) return 0.0;
  const std::size_t i = std::min(from.index, path.size() - 2);
  const double segment = (path[i + 1] - path[i]).norm();
  if (to > i) {
    double length = (1.0 - from.fraction) * segment;
    for (std::size_t k = i + 1; k < to; ++k) length += (path[k + 1] - path[k]).norm();
    return length;
  }
  double length = -from.fraction * segment;
  for (std::size_t k = to; k < i; ++k) length -= (path[k + 1] - path[k]).norm();
  return length;
}

double remaining_length(std::span<const Eigen::Vector2d> path, const PathProjection& from) {
  return path.size() < 2 ? 0.0 : along_path(path, from, path.size() - 1);
}

Eigen::Vector2d lookahead_point(std::span<const Eigen::Vector2d> path, const PathProjection& from,
                                const Eigen::Vector2d& position, double distance) {
  const double r2 = distance * distance;
  Eigen::Vector2d start = from.point;
  for (std::size_t k = from.index + 1; k < path.size(); ++k) {
    const Eigen::Vector2d& end = path[k];
    if ((end - position).squaredNorm() >= r2) {
      // The segment from inside the circle to outside it crosses the circle once: solve |start + u·d − p| = r.
      const Eigen::Vector2d d = end - start;
      const Eigen::Vector2d f = start - position;
      const double a = d.squaredNorm();
      if (!(a > 0.0)) return end;
      const double b = f.dot(d);
      const double c = f.squaredNorm() - r2;
      const double u = (-b + std::sqrt(std::max(0.0, b * b - a * c))) / a;
      return start + std::clamp(u, 0.0, 1.0) * d;
    }
    start = end;
  }
  return path.back();
}

PursuitOutput pursuit_control(TrackingLaw law, const PursuitParams& params, const Pose2& pose,
                              const PursuitInput& input) {
  PursuitOutput out;
  const std::span<const Eigen::Vector2d> path = input.path;
  const Eigen::Vector2d position(pose.x, pose.y);
  const PathProjection nearest = closest_point(path, position);
  out.along_error = along_path(path, nearest, std::min(input.now, path.size() - 1));

  const bool regulated = law == TrackingLaw::regulated_pure_pursuit;
  const double distance = regulated ? lookahead_distance(input.speed, params) : params.lookahead_dist;
  out.lookahead = lookahead_point(path, nearest, position, distance);
  if (input.reference_ended && (path.back() - position).norm() <= params.goal_dist_tol) return out;

  const double c = std::cos(pose.heading);
  const double s = std::sin(pose.heading);
  const Eigen::Vector2d offset = out.lookahead - position;
  const Eigen::Vector2d local(c * offset.x() + s * offset.y(), -s * offset.x() + c * offset.y());
  const double curvature = pursuit_curvature(local);

  // Plain pure pursuit ignores time; a formation cannot, so the schedule's speed is corrected by how far
  // the robot trails (or leads) its reference point along the path. It does not reverse: ahead, it waits.
  double v = std::max(0.0, input.reference_speed + params.along_track_gain * out.along_error);
  if (regulated) {
    if (const std::optional<VelocityCommand> turn = rotate_to_heading(std::atan2(local.y(), local.x()), params)) {
      out.command = *turn;
      out.rotating = true;
      return out;
    }
    v = curvature_regulated_speed(v, curvature, params.regulated_linear_scaling_min_radius,
                                  params.regulated_linear_scaling_min_speed);
    if (input.ends_at_goal && remaining_length(path, nearest) < params.approach_velocity_scaling_dist) {
      v = approach_scaled_speed(v, (path.back() - position).norm(), params.approach_velocity_scaling_dist,
                                params.min_approach_linear_velocity);
    }
  }
  out.command = {v, v * curvature};
  return out;
}

}  // namespace formation
