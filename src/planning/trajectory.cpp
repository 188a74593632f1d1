#include "formation/planning/trajectory.hpp"

#include <cmath>

#include "formation/core/validation.hpp"

namespace formation {

TimeGrid::TimeGrid(double duration, double dt) : duration_(duration), dt_(dt) {
  require_non_negative("duration", duration);
  require_positive("sample_times dt", dt);
  // Integer steps avoid accumulating t += dt; a last step shorter than dt/1e6 would duplicate t_max.
  const auto full_steps = static_cast<std::size_t>(std::floor(duration / dt * (1.0 + 1e-12)));
  size_ = full_steps + (duration - static_cast<double>(full_steps) * dt > dt * 1e-6 ? 2 : 1);
}

std::vector<double> sample_times(double duration, double dt) {
  const TimeGrid grid(duration, dt);
  std::vector<double> times(grid.size());
  for (std::size_t k = 0; k < grid.size(); ++k) times[k] = grid[k];
  return times;
}

LeaderTrajectory::LeaderTrajectory(ArcLengthTable arc, MotionProfile profile, double wheel_base)
    : arc_(std::move(arc)), profile_(std::move(profile)), wheel_base_(wheel_base) {
  require_positive("LeaderTrajectory wheel_base", wheel_base);
}

LeaderTrajectory::Kinematics LeaderTrajectory::kinematics_at(double t) const {
  const ProfileSample sample = profile_.at(t);
  return kinematics_of(sample, arc_.parameter_at(sample.s));
}

LeaderTrajectory::Kinematics LeaderTrajectory::kinematics_of(const ProfileSample& sample, double u) const {
  const PathPoint point = arc_.path().evaluate(u);
  return {sample, point, point.curvature()};
}

FrameMotion at_speed(const FrameMotion& geometry, double v, double a) {
  FrameMotion motion = geometry;
  motion.velocity = v * geometry.velocity;
  motion.acceleration = a * geometry.velocity + v * v * geometry.acceleration;
  motion.omega = v * geometry.omega;
  motion.alpha = a * geometry.omega + v * v * geometry.alpha;
  return motion;
}

namespace {

// The path at arc length s; beyond its ends, the end segments' polynomials continued (every derivative
// continuous), so that differences along s near the ends need no one-sided stencils.
PathPoint point_at(const ArcLengthTable& arc, double s) {
  if (s >= 0.0 && s <= arc.length()) return arc.path().evaluate(arc.parameter_at(s));
  const bool before = s < 0.0;
  const PolynomialSegment& segment = before ? arc.path().segments().front() : arc.path().segments().back();
  const double end = before ? 0.0 : 1.0;
  const double beyond = before ? s : s - arc.length();
  const double speed = segment.derivative(end, 1).norm();
  double u = speed > 0.0 ? end + beyond / speed : end;
  for (int iteration = 0; iteration < 4 && speed > 0.0; ++iteration) {
    u -= (gauss_legendre_length(segment, end, u) - beyond) / segment.derivative(u, 1).norm();
  }
  return {segment.derivative(u, 0), segment.derivative(u, 1), segment.derivative(u, 2), segment.derivative(u, 3)};
}

}  // namespace

FrameMotion LeaderTrajectory::geometry_at(double s) const { return geometry_of(point_at(arc_, s)); }

FrameMotion LeaderTrajectory::geometry_of(const PathPoint& point) {
  const double heading = point.heading();
  const Eigen::Vector2d tangent(std::cos(heading), std::sin(heading));
  const double curvature = point.curvature();
  FrameMotion geometry;
  geometry.position = point.position;
  geometry.velocity = tangent;
  geometry.acceleration = curvature * Eigen::Vector2d(-tangent.y(), tangent.x());
  geometry.heading = heading;
  geometry.omega = curvature;
  geometry.alpha = point.curvature_rate();
  return geometry;
}

FrameMotion LeaderTrajectory::motion_at(double t) const {
  const ProfileSample sample = profile_.at(t);
  return at_speed(geometry_at(sample.s), sample.v, sample.a);
}

ReferenceState LeaderTrajectory::state_at(double t) const { return state_of(t, kinematics_at(t)); }

ReferenceState LeaderTrajectory::state_of(double t, const Kinematics& k) const {
  const double omega = k.sample.v * k.curvature;
  const WheelSpeeds wheels = wheel_speeds(k.sample.v, omega, wheel_base_);
  return {t,     k.point.position.x(), k.point.position.y(), k.point.heading(), k.sample.v,
          omega, k.curvature,          wheels.left,          wheels.right,      k.sample.a};
}

LeaderSample LeaderTrajectory::sample_at(double t) const { return sample_of(t, kinematics_at(t)); }

LeaderSample LeaderTrajectory::sample_at(double t, ArcLengthCursor& cursor) const {
  const ProfileSample sample = profile_.at(t);
  return sample_of(t, kinematics_of(sample, cursor.parameter_at(sample.s)));
}

LeaderSample LeaderTrajectory::sample_of(double t, const Kinematics& k) const {
  // Within the path both are the same point; beyond its ends (a rounding past them) geometry_at continues it.
  const bool inside = k.sample.s >= 0.0 && k.sample.s <= arc_.length();
  return {k.sample, state_of(t, k), inside ? geometry_of(k.point) : geometry_at(k.sample.s)};
}

PaperVelocity LeaderTrajectory::paper_at(double t) const {
  const Kinematics k = kinematics_at(t);
  return paper_wheel_speeds(k.sample.v, k.curvature, wheel_base_);
}

}  // namespace formation
