#include "formation/planning/follower.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"

namespace formation {

namespace {
Eigen::Matrix2d rotation(const Eigen::Vector2d& unit) {
  return (Eigen::Matrix2d() << unit.x(), -unit.y(), unit.y(), unit.x()).finished();
}
Eigen::Matrix2d rotation(double angle) { return rotation(heading_vector(angle)); }
Eigen::Vector2d perpendicular(const Eigen::Vector2d& v) { return {-v.y(), v.x()}; }  // J·v, J the 90° rotation
double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }
// Below this speed a reference is treated as at rest; far below any speed a robot drives.
constexpr double kRestSpeed = 1e-9;
// Along its heading or against it (reversing), for a point moving with d1 = dp/ds.
double moving_sign(const Eigen::Vector2d& d1, const Eigen::Vector2d& forward) { return d1.dot(forward) >= 0.0 ? 1.0 : -1.0; }
// dθ/ds of a point moving with d1, d2, |d1| = gain.
double turn_rate(const Eigen::Vector2d& d1, const Eigen::Vector2d& d2, double gain) { return cross(d1, d2) / (gain * gain); }
}  // namespace

Eigen::Vector2d follower_position(const Eigen::Vector2d& parent_position, double parent_heading,
                                  const Eigen::Vector2d& offset) {
  return parent_position + rotation(parent_heading) * offset;
}

Eigen::Vector2d heading_vector(double heading) { return {std::cos(heading), std::sin(heading)}; }

FrameMotion attached_point_motion(const FrameMotion& frame, const Eigen::Vector2d& offset) {
  return attached_point_motion(frame, offset, heading_vector(frame.heading));
}

FrameMotion attached_point_motion(const FrameMotion& frame, const Eigen::Vector2d& offset,
                                  const Eigen::Vector2d& heading) {
  const Eigen::Vector2d arm = rotation(heading) * offset;
  FrameMotion point = frame;
  point.position = frame.position + arm;
  point.velocity = frame.velocity + frame.omega * perpendicular(arm);
  point.acceleration = frame.acceleration + frame.alpha * perpendicular(arm) - frame.omega * frame.omega * arm;
  return point;
}

FrameMotion attached_point_motion(const FrameMotion& frame, const OffsetMotion& offset,
                                  const Eigen::Vector2d& heading) {
  const Eigen::Matrix2d turn = rotation(heading);
  const Eigen::Vector2d arm = turn * offset.offset;
  const Eigen::Vector2d drift = turn * offset.rate;  // R·ȯ: the offset's own motion, seen in the world
  FrameMotion point = frame;
  point.position = frame.position + arm;
  point.velocity = frame.velocity + frame.omega * perpendicular(arm) + drift;
  point.acceleration = frame.acceleration + frame.alpha * perpendicular(arm) - frame.omega * frame.omega * arm +
                       2.0 * frame.omega * perpendicular(drift) + turn * offset.accel;
  return point;
}

ReferenceState reference_from_motion(double t, const FrameMotion& point, double forward_heading, double rest_omega,
                                     double wheel_base) {
  return reference_from_motion(t, point, forward_heading, heading_vector(forward_heading), rest_omega, wheel_base);
}

ReferenceState reference_from_motion(double t, const FrameMotion& point, double forward_heading,
                                     const Eigen::Vector2d& forward, double rest_omega, double wheel_base) {
  // A moving point's time derivatives are its geometry at unit speed; only the standstill differs.
  if (point.velocity.norm() > kRestSpeed) {
    return reference_from_geometry(t, point, forward_heading, forward, rest_omega, 1.0, 0.0, wheel_base);
  }
  const Eigen::Vector2d& a = point.acceleration;
  const bool starting = a.norm() > kRestSpeed;
  const double sign = (!starting || a.dot(forward) >= 0.0) ? 1.0 : -1.0;
  ReferenceState state;
  state.t = t;
  state.x = point.position.x();
  state.y = point.position.y();
  state.heading = starting ? wrap_angle(std::atan2(sign * a.y(), sign * a.x())) : wrap_angle(forward_heading);
  state.omega = rest_omega;
  state.accel = sign * a.norm();
  const WheelSpeeds wheels = wheel_speeds(state.v, state.omega, wheel_base);
  state.v_left = wheels.left;
  state.v_right = wheels.right;
  return state;
}

ReferenceState reference_from_geometry(double t, const FrameMotion& point, double forward_heading, double rest_turn,
                                       double v, double a, double wheel_base) {
  return reference_from_geometry(t, point, forward_heading, heading_vector(forward_heading), rest_turn, v, a,
                                 wheel_base);
}

ReferenceState reference_from_geometry(double t, const FrameMotion& point, double forward_heading,
                                       const Eigen::Vector2d& forward, double rest_turn, double v, double a,
                                       double wheel_base) {
  const Eigen::Vector2d& d1 = point.velocity;
  const Eigen::Vector2d& d2 = point.acceleration;
  const double gain = d1.norm();  // metres the point moves per metre of the leader's arc
  ReferenceState state;
  state.t = t;
  state.x = point.position.x();
  state.y = point.position.y();
  if (gain > kRestSpeed) {
    const double sign = moving_sign(d1, forward);
    const double turn = turn_rate(d1, d2, gain);
    state.heading = wrap_angle(std::atan2(sign * d1.y(), sign * d1.x()));
    state.v = sign * gain * v;
    state.omega = v * turn;
    state.curvature = sign * turn / gain;
    state.accel = sign * (a * gain + v * v * d1.dot(d2) / gain);
  } else {
    state.heading = wrap_angle(forward_heading);
    state.omega = v * rest_turn;
  }
  const WheelSpeeds wheels = wheel_speeds(state.v, state.omega, wheel_base);
  state.v_left = wheels.left;
  state.v_right = wheels.right;
  return state;
}

GeometryTurn turn_from_geometry(const FrameMotion& point, const Eigen::Vector2d& forward, double rest_turn) {
  const Eigen::Vector2d& d1 = point.velocity;
  const double gain = d1.norm();
  if (!(gain > kRestSpeed)) return {forward, 0.0, rest_turn};
  const double sign = moving_sign(d1, forward);
  return {(sign / gain) * d1, sign * gain, turn_rate(d1, point.acceleration, gain)};
}

std::vector<PaperVelocity> paper_follower_velocities(const std::vector<Eigen::Vector2d>& positions,
                                                     const std::vector<double>& times, double wheel_base) {
  if (positions.size() != times.size()) {
    throw std::invalid_argument("paper_follower_velocities: " + std::to_string(positions.size()) + " positions but " +
                                std::to_string(times.size()) + " times");
  }
  for (std::size_t k = 1; k < times.size(); ++k) {
    if (!(times[k] > times[k - 1])) {
      throw std::invalid_argument("paper_follower_velocities: times must increase, but times[" + std::to_string(k) +
                                  "] = " + format_value(times[k]) + " follows " + format_value(times[k - 1]));
    }
  }
  std::vector<PaperVelocity> result(positions.size());
  double last_curvature = 0.0;
  for (std::size_t k = 1; k < positions.size(); ++k) {
    const double v =
        (positions[k] - positions[k - 1]).norm() / (times[k] - times[k - 1]);  // eq (22) on successive samples
    if (k + 1 < positions.size())
      last_curvature = circumcircle_curvature(positions[k - 1], positions[k], positions[k + 1]);
    result[k] = paper_wheel_speeds(v, last_curvature, wheel_base);  // eq (23)–(25)
  }
  return result;
}

ReferenceState follower_reference(double t, const FrameMotion& parent, const Eigen::Vector2d& offset,
                                  double wheel_base) {
  return follower_reference(t, parent, offset, heading_vector(parent.heading), wheel_base);
}

ReferenceState follower_reference(double t, const FrameMotion& parent, const OffsetMotion& offset,
                                  double wheel_base) {
  return follower_reference(t, parent, offset, heading_vector(parent.heading), wheel_base);
}

ReferenceState follower_reference(double t, const FrameMotion& parent, const Eigen::Vector2d& offset,
                                  const Eigen::Vector2d& heading, double wheel_base) {
  return reference_from_motion(t, attached_point_motion(parent, offset, heading), parent.heading, heading,
                               parent.omega, wheel_base);
}

ReferenceState follower_reference(double t, const FrameMotion& parent, const OffsetMotion& offset,
                                  const Eigen::Vector2d& heading, double wheel_base) {
  return reference_from_motion(t, attached_point_motion(parent, offset, heading), parent.heading, heading,
                               parent.omega, wheel_base);
}

}  // namespace formation
