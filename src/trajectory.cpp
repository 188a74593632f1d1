#include "formation/trajectory.hpp"

#include <cmath>

#include "formation/validation.hpp"

namespace formation {

std::vector<double> sample_times(double duration, double dt) {
  require_non_negative("duration", duration);
  require_positive("sim.dt", dt);
  // Integer steps avoid accumulating t += dt; a last step shorter than dt/1e6 would duplicate t_max.
  const auto full_steps = static_cast<std::size_t>(std::floor(duration / dt * (1.0 + 1e-12)));
  std::vector<double> times;
  times.reserve(full_steps + 2);
  for (std::size_t k = 0; k <= full_steps; ++k) times.push_back(static_cast<double>(k) * dt);
  if (duration - times.back() > dt * 1e-6) {
    times.push_back(duration);
  } else {
    times.back() = duration;
  }
  return times;
}

LeaderTrajectory::LeaderTrajectory(ArcLengthTable arc, MotionProfile profile, double wheel_base)
    : arc_(std::move(arc)), profile_(std::move(profile)), wheel_base_(wheel_base) {
  require_positive("robot.wheel_base", wheel_base);
}

LeaderTrajectory::Kinematics LeaderTrajectory::kinematics_at(double t) const {
  const ProfileSample sample = profile_.at(t);
  const PathPoint point = arc_.path().evaluate(arc_.parameter_at(sample.s));
  return {sample, point, point.curvature()};
}

FrameMotion LeaderTrajectory::motion_at(double t) const {
  const Kinematics k = kinematics_at(t);
  const double heading = k.point.heading();
  const Eigen::Vector2d tangent(std::cos(heading), std::sin(heading));
  const Eigen::Vector2d normal(-tangent.y(), tangent.x());
  const double v = k.sample.v;
  FrameMotion motion;
  motion.position = k.point.position;
  motion.velocity = v * tangent;
  motion.acceleration = k.sample.a * tangent + v * v * k.curvature * normal;
  motion.heading = heading;
  motion.omega = v * k.curvature;
  // ω = v·κ(s) ⇒ dω/dt = a·κ + v²·dκ/ds.
  motion.alpha = k.sample.a * k.curvature + v * v * k.point.curvature_rate();
  return motion;
}

ReferenceState LeaderTrajectory::state_at(double t) const {
  const Kinematics k = kinematics_at(t);
  const double omega = k.sample.v * k.curvature;
  const WheelSpeeds wheels = wheel_speeds(k.sample.v, omega, wheel_base_);
  return {t, k.point.position.x(), k.point.position.y(), k.point.heading(), k.sample.v, omega, k.curvature,
          wheels.left, wheels.right, k.sample.a};
}

PaperVelocity LeaderTrajectory::paper_at(double t) const {
  const Kinematics k = kinematics_at(t);
  return paper_wheel_speeds(k.sample.v, k.curvature, wheel_base_);
}

}  // namespace formation
