#include "formation/planning/plan.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <type_traits>
#include <unordered_map>
#include <utility>

#include "formation/core/proximity.hpp"
#include "formation/core/validation.hpp"
#include "formation/planning/plan_work.hpp"
#include "formation/planning/route.hpp"

namespace formation {

std::string to_string(ViolationKind kind) { return enum_name<ViolationKind>(kViolationKindNames, kind); }

std::string Violation::describe(const std::string& robot) const {
  const std::string from = " from t = " + format_value(first_time_s) + " s (worst " + format_value(worst_value);
  switch (kind) {
    case ViolationKind::reverse:
      return robot + ": would have to reverse (v = " + format_value(first_value) + " m/s)" + from +
             " m/s at t = " + format_value(worst_time_s) +
             " s); a follower beyond the leader's turning centre cannot keep its place";
    case ViolationKind::wheel_accel:
      return robot + ": wheel acceleration " + format_value(first_value) + " m/s^2 exceeds robot.max_wheel_accel " +
             format_value(limit) + " m/s^2" + from + " m/s^2 at t = " + format_value(worst_time_s) + " s)";
    case ViolationKind::wheel_speed: break;
  }
  return robot + ": wheel speed " + format_value(first_value) + " m/s exceeds robot.max_wheel_speed " +
         format_value(limit) + " m/s" + from + " m/s at t = " + format_value(worst_time_s) + " s)";
}

namespace {

// "comes within 0.4 m of rock", "enters rock by 0.2 m", "leaves the arena by 0.1 m".
std::string how_near(const ClearancePoint& point) {
  if (point.distance_m >= 0.0) return "comes within " + format_value(point.distance_m) + " m of " + point.to;
  if (point.to == "the arena's wall") return "leaves the arena by " + format_value(-point.distance_m) + " m";
  return "enters " + point.to + " by " + format_value(-point.distance_m) + " m";
}

std::string at_point(const ClearancePoint& point) {
  return " at t = " + format_value(point.time_s) + " s ([" + format_value(point.position.x()) + ", " +
         format_value(point.position.y()) + "])";
}

}  // namespace

std::string RobotClearance::describe(const std::string& robot, double required_m) const {
  const ClearancePoint& first = breach.value_or(least);
  return robot + ": " + how_near(first) + at_point(first) +
         ", closer than robot.radius + robot.clearance = " + format_value(required_m) +
         " m (nearest: " + how_near(least) + at_point(least) + ")";
}

std::vector<std::string> Plan::refusals() const {
  std::vector<std::string> reasons;
  for (const RobotPlan& robot : robots) {
    for (const Violation& violation : robot.violations) reasons.push_back(violation.describe(robot.name));
  }
  for (const RobotPlan& robot : robots) {
    if (robot.clearance && robot.clearance->breach) {
      reasons.push_back(robot.clearance->describe(robot.name, params.robot.radius + params.robot.clearance));
    }
  }
  if (robots.size() > 1 && closest.distance_m < params.robot.min_separation) {
    reasons.push_back(closest.a + " and " + closest.b + " come within " + format_value(closest.distance_m) +
                      " m of each other at t = " + format_value(closest.time_s) +
                      " s, closer than robot.min_separation " + format_value(params.robot.min_separation) + " m");
  }
  return reasons;
}

std::optional<std::size_t> Plan::index_of(const std::string& name) const {
  const auto found = std::find_if(robots.begin(), robots.end(), [&](const RobotPlan& r) { return r.name == name; });
  if (found == robots.end()) return std::nullopt;
  return static_cast<std::size_t>(found - robots.begin());
}

std::optional<std::size_t> Plan::parent_of(std::size_t robot) const {
  if (robot == 0 || robot >= robots.size()) return std::nullopt;
  return robots[robot].parent_index;
}

std::vector<std::size_t> Plan::children_of(std::size_t robot) const {
  std::vector<std::size_t> children;
  for (std::size_t i = 1; i < robots.size(); ++i) {
    if (parent_of(i) == robot) children.push_back(i);
  }
  return children;
}

bool Plan::flat() const {
  return std::none_of(robots.begin(), robots.end(),
                      [](const RobotPlan& robot) { return robot.parent_index.value_or(0) != 0; });
}

std::size_t Plan::depth_of(std::size_t robot) const {
  std::size_t depth = 0;
  // Planning rules out cycles; the bound only guards against a plan edited by hand.
  for (std::optional<std::size_t> at = robot; depth <= robots.size(); ++depth) {
    at = parent_of(*at);
    if (!at) break;
  }
  return depth;
}

void ViolationTracker::add(const ReferenceState& state) {
  // A hair of tolerance so that a wheel exactly at its limit (a plan scaled to it) is not reported.
  constexpr double kTolerance = 1e-9;
  const auto record = [&](ViolationKind kind, double value, double limit, auto worse) {
    std::optional<Violation>& found = found_[static_cast<std::size_t>(kind)];
    if (!found) {
      found = Violation{kind, state.t, value, state.t, value, limit};
    } else if (worse(found->worst_value)) {
      found->worst_time_s = state.t;
      found->worst_value = value;
    }
  };
  const double accel_limit = limits_.max_wheel_accel + kTolerance;
  double accel = 0.0;
  const double dt = state.t - previous_t_;
  if (started_ && dt > 0.0) {
    // The larger wheel's |Δv|/dt: the bits of the larger quotient (rounding is monotone), divided out only
    // where it may exceed the limit (a margin far above rounding), a division per sample saved.
    const double change = std::max(std::abs(state.v_left - previous_left_), std::abs(state.v_right - previous_right_));
    if (change > accel_limit * dt * (1.0 - 1e-12)) accel = change / dt;
  }
  if (accel > accel_limit) {
    record(ViolationKind::wheel_accel, accel, limits_.max_wheel_accel, [&](double worst) { return accel > worst; });
  }
  const double wheel = std::max(std::abs(state.v_left), std::abs(state.v_right));
  if (wheel > limits_.max_wheel_speed + kTolerance) {
    record(ViolationKind::wheel_speed, wheel, limits_.max_wheel_speed, [&](double worst) { return wheel > worst; });
  }
  if (state.v < -kTolerance) {
    record(ViolationKind::reverse, state.v, 0.0, [&](double worst) { return state.v < worst; });
  }
  started_ = true;
  previous_t_ = state.t;
  previous_left_ = state.v_left;
  previous_right_ = state.v_right;
}

std::vector<Violation> ViolationTracker::violations() const {
  std::vector<Violation> violations;
  for (const std::optional<Violation>& found : found_) {
    if (found) violations.push_back(*found);
  }
  return violations;
}

std::vector<Violation> find_violations(const std::vector<ReferenceState>& states, const RobotParams& robot) {
  ViolationTracker tracker(robot);
  for (const ReferenceState& state : states) tracker.add(state);
  return tracker.violations();
}

std::vector<WheelSpeeds> wheel_accelerations(const std::vector<ReferenceState>& states) {
  std::vector<WheelSpeeds> accelerations(states.size());
  for (std::size_t k = 1; k < states.size(); ++k) {
    const double dt = states[k].t - states[k - 1].t;
    if (dt <= 0.0) continue;
    accelerations[k] = {(states[k].v_left - states[k - 1].v_left) / dt,
                        (states[k].v_right - states[k - 1].v_right) / dt};
  }
  return accelerations;
}

namespace {

// A schedule's offset when the leader is at arc length s, its rates per metre of s (offset_along_path).
OffsetMotion offset_at_arc(const MotionProfile& profile, const OffsetSchedule& schedule, double s) {
  const double t = profile.time_at(s);
  const ProfileSample leader = profile.at(t);
  return offset_along_path(schedule.at(t), leader.v, leader.a);
}

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// turn_from_geometry's threshold: below it a point is at the frame's centre of rotation.
constexpr double kPassRestGain = 1e-9;

// The path's frame at u with its unit tangent p'/|p'| and no angle (heading 0): what a plan pass turns its
// followers with, in place of LeaderTrajectory::geometry_at's (cos, sin) of atan2. κ and dκ/ds are
// PathPoint::curvature's and curvature_rate's formulas on one square root.
FrameMotion path_frame(const PathPoint& point) {
  const double speed = point.d1.norm();
  FrameMotion geometry;
  geometry.position = point.position;
  if (!(speed > 0.0)) {
    geometry.velocity = {1.0, 0.0};
    return geometry;
  }
  const double inverse = 1.0 / speed;
  const double inverse3 = inverse * inverse * inverse;
  const Eigen::Vector2d tangent = inverse * point.d1;
  const double bend = cross(point.d1, point.d2);
  const double curvature = bend * inverse3;
  geometry.velocity = tangent;
  geometry.acceleration = curvature * Eigen::Vector2d(-tangent.y(), tangent.x());
  geometry.omega = curvature;
  geometry.alpha = (cross(point.d1, point.d3) - 3.0 * bend * point.d1.dot(point.d2) * inverse * inverse) * inverse3 *
                   inverse;
  return geometry;
}

// The leader's frame at arc length s for a plan pass: the spline's u inside the path, geometry_at's
// continuation beyond its ends.
FrameMotion pass_geometry(const LeaderTrajectory& leader, const ArcLengthSpline& spline, double s, std::size_t& hint) {
  if (!(s >= 0.0 && s <= leader.arc().length())) return leader.geometry_at(s);
  return path_frame(leader.arc().path().evaluate(spline.parameter_at(s, hint)));
}

// m: the step of a tree's differenced θ'', balancing its truncation (h²) against rounding (ε/h).
constexpr double kTreeStep = 1e-3;

// A frame along s as a plan pass turns its followers with: position, p', p'', θ', θ'' and (cos, sin) of its
// heading; and what rigid_turn makes of it, θ'' left to the caller, with the point's gain v_f/v.
struct RigidFrame {
  double px, py, vx, vy, ax, ay, omega, alpha, c, s;
};
struct RigidTurn {
  double px, py, vx, vy, ax, ay, omega, c, s, gain;
};

// The frame of a point at a constant offset (ox, oy) in `frame`, for a plan pass: attached_point_motion and
// turn_from_geometry written out, with one square root and one division, and no branch, so that a loop over
// independent frames (PassSampler::Tree) overlaps them. At the frame's centre of rotation (no gain), the
// frame's own turn and heading, as turn_from_geometry's rest.
inline RigidTurn rigid_turn(const RigidFrame& frame, double ox, double oy) {
  const double ax = frame.c * ox - frame.s * oy;
  const double ay = frame.s * ox + frame.c * oy;
  const double w = frame.omega;
  const double w2 = w * w;
  const double d1x = frame.vx - w * ay;
  const double d1y = frame.vy + w * ax;
  const double d2x = frame.ax - frame.alpha * ay - w2 * ax;
  const double d2y = frame.ay + frame.alpha * ax - w2 * ay;
  const double gain = std::sqrt(d1x * d1x + d1y * d1y);
  const bool moving = gain > kPassRestGain;
  const double sign = d1x * frame.c + d1y * frame.s >= 0.0 ? 1.0 : -1.0;
  // Every value made, then the rest's chosen: selects the compiler turns into blends.
  const double inverse = 1.0 / (moving ? gain : 1.0);
  const double turn = (d1x * d2y - d1y * d2x) * inverse * inverse;
  const double c = sign * inverse * d1x;
  const double s = sign * inverse * d1y;
  const double signed_gain = sign * gain;
  return {frame.px + ax,
          frame.py + ay,
          d1x,
          d1y,
          d2x,
          d2y,
          moving ? turn : w,
          moving ? c : frame.c,
          moving ? s : frame.s,
          moving ? signed_gain : 0.0};
}

// Every robot's frame along the leader's arc length s (rates per metre of s, see at_speed) in a tree of
// followers: a follower's frame turns with its own heading, whose rate θ'' is a difference of its exact θ'
// at s ± h. A robot's frames at one sample are made once, from its parent's at the same arc lengths (the
// stencil s − h, s, s + h), so that a robot costs the same at any depth: θ'' is central at s and, at the
// stencil's ends, one-sided for a follower of a follower and central for a follower of the leader, whose
// path gives its frame exactly at any s (docs/design.md, "The cost model"). Along s rather than in time,
// nothing divides by a speed that vanishes when the formation stands still. `kPass`: the frames of a plan
// pass (PassSampler), the leader's u from its ArcLengthSpline, each heading's (cos, sin) the unit vector of
// its p' (turn_from_geometry) rather than of an angle, and references with no heading.
template <bool kPass = false>
class TreeFrames {
  // A frame and (cos, sin) of its heading, made once for all its followers; for a pass, also its gain (v_f/v).
  struct Frame {
    FrameMotion motion;
    Eigen::Vector2d heading{1.0, 0.0};
    double gain{0.0};
  };

 public:
  /// For every robot of the tree (a pass over the plan's samples), or for `robot` and its ancestors only:
  /// its reference, and its own frame too when `own_frame` (O(depth), whatever the formation's size).
  TreeFrames(const LeaderTrajectory& leader, const std::vector<RobotPlan>& robots, double wheel_base,
             std::optional<std::size_t> robot = std::nullopt, bool own_frame = false)
      : leader_(leader), robots_(robots), wheel_base_(wheel_base), all_(!robot) {
    if (robot) {
      // A robot's frame at s needs its parent's at s ± h too, and so on up to the leader.
      std::uint8_t below = own_frame ? 1 : 0;
      if (own_frame && *robot != 0) members_.push_back(*robot);
      for (std::size_t at = parent_index(*robot); at != 0; at = parent_index(at)) members_.push_back(at);
      std::reverse(members_.begin(), members_.end());
      need_.assign(members_.size(), 0);
      for (std::size_t m = members_.size(); m-- > 0;) {
        need_[m] = below >= 1 ? 2 : 1;
        if (own_frame && m + 1 == members_.size()) need_[m] = 1;
        below = need_[m];
      }
    } else {
      members_.resize(robots.size() > 0 ? robots.size() - 1 : 0);
      for (std::size_t m = 0; m < members_.size(); ++m) members_[m] = m + 1;
      need_.assign(members_.size(), 0);
      // Heights from the leaves up: each follower comes after its parent.
      for (std::size_t r = robots.size(); r-- > 1;) {
        const std::size_t parent = parent_index(r);
        if (parent != 0) need_[parent - 1] = std::max<std::uint8_t>(need_[parent - 1], need_[r - 1] >= 1 ? 2 : 1);
      }
    }
    for (std::size_t m = 0; m < members_.size(); ++m) {
      if (parent_index(members_[m]) == 0) leader_need_ = std::max(leader_need_, need_[m]);
    }
    frames_.resize(members_.size());
  }

  /// A plan pass's frames of every robot, the leader's u from `spline`.
  TreeFrames(const LeaderTrajectory& leader, const std::vector<RobotPlan>& robots, double wheel_base,
             const ArcLengthSpline& spline)
      : TreeFrames(leader, robots, wheel_base) {
    spline_ = &spline;
  }

  /// Makes the frames the robots need at time t (after the plan's end, at rest at the goal).
  void update(double t) {
    const ProfileSample sample = leader_.profile().at(t);
    leader_sample_ = t <= leader_.duration() ? sample : ProfileSample{sample.s, 0.0, 0.0};
    const double s = leader_sample_.s;
    leader_at_s_ = geometry(s);
    if (leader_need_ >= 1) {
      leader_side_ = {geometry(s - h), geometry(s + h)};
    }
    if (leader_need_ >= 2) {
      leader_ends_ = {geometry((s - h) - h), geometry((s - h) + h), geometry((s + h) - h), geometry((s + h) + h)};
    }
    for (std::size_t m = 0; m < members_.size(); ++m) {
      if (need_[m] >= 1) follower_frames(m, s);
    }
  }

  /// Robot r's (a follower's) reference at time t, from its parent's frame made by update(t); for a pass,
  /// its position, speeds and wheel speeds alone (from its own frame when it has one).
  [[nodiscard]] ReferenceState reference(std::size_t r, double t) {
    const std::size_t parent = parent_index(r);
    const Frame& frame = parent == 0 ? leader_at_s_ : frames_[slot(parent)][1];
    if constexpr (kPass) {
      const double v = leader_sample_.v;
      const bool framed = all_ && need_[r - 1] >= 1;
      FrameMotion point;
      GeometryTurn unit;
      if (framed) {
        point = frames_[r - 1][1].motion;
        unit = {frames_[r - 1][1].heading, frames_[r - 1][1].gain, point.omega};
      } else if (robots_[r].schedule.constant()) {
        const Frame own = rigid_unit_frame(frame, robots_[r].offset);
        point = own.motion;
        unit = {own.heading, own.gain, own.motion.omega};
      } else {
        point = attach(frame, r, leader_sample_.s);
        unit = turn_from_geometry(point, frame.heading, frame.motion.omega);
      }
      ReferenceState state;
      state.t = t;
      state.x = point.position.x();
      state.y = point.position.y();
      state.v = unit.gain * v;
      state.omega = v * unit.turn;
      const WheelSpeeds wheels = wheel_speeds(state.v, state.omega, wheel_base_);
      state.v_left = wheels.left;
      state.v_right = wheels.right;
      return state;
    }
    return reference_from_geometry(t, attach(frame, r, leader_sample_.s), frame.motion.heading, frame.heading,
                                   frame.motion.omega,
                                   leader_sample_.v, leader_sample_.a, wheel_base_);
  }

  /// The motion in time of robot r's frame at the time of update (0 the leader).
  [[nodiscard]] FrameMotion motion(std::size_t r) const {
    return at_speed(r == 0 ? leader_at_s_.motion : frames_[slot(r)][1].motion, leader_sample_.v, leader_sample_.a);
  }

  /// The frames made so far, each a robot's point at one arc length (the leader's counting
  /// kLeaderFrameWeight): the work tree_frames_per_sample counts.
  [[nodiscard]] std::size_t frames() const noexcept { return frames_made_; }

 private:
  static constexpr double h = kTreeStep;

  // The leader's path at s; beyond its ends its end segments continue, so that a stencil reaching past
  // them sees no jump that each robot further down the tree would differentiate again.
  [[nodiscard]] Frame geometry(double s) {
    frames_made_ += kLeaderFrameWeight;
    if constexpr (kPass) {
      const FrameMotion motion = pass_geometry(leader_, *spline_, s, hint_);
      return {motion, motion.velocity, 0.0};
    }
    const FrameMotion motion = leader_.geometry_at(s);
    return {motion, heading_vector(motion.heading), 0.0};
  }

  // Follower r's point in the frame `parent` at arc length s, its heading and θ' those of the robot that
  // drives through it (its reference at unit speed along s); θ'' is set by the caller.
  [[nodiscard]] Frame unit_frame(std::size_t r, const Frame& parent, double s) {
    ++frames_made_;
    if constexpr (kPass) {
      if (robots_[r].schedule.constant()) return rigid_unit_frame(parent, robots_[r].offset);
    }
    FrameMotion point = attach(parent, r, s);
    if constexpr (kPass) {
      const GeometryTurn unit = turn_from_geometry(point, parent.heading, parent.motion.omega);
      point.omega = unit.turn;
      return {point, unit.heading, unit.gain};
    }
    const ReferenceState unit = reference_from_geometry(0.0, point, parent.motion.heading, parent.heading,
                                                        parent.motion.omega, 1.0, 0.0, wheel_base_);
    point.heading = unit.heading;
    point.omega = unit.omega;
    return {point, heading_vector(point.heading), 0.0};
  }

  // unit_frame of a point at a constant offset, for a pass (rigid_turn).
  [[nodiscard]] static Frame rigid_unit_frame(const Frame& parent, const Eigen::Vector2d& offset) {
    const FrameMotion& frame = parent.motion;
    const RigidTurn turn = rigid_turn({frame.position.x(), frame.position.y(), frame.velocity.x(), frame.velocity.y(),
                                       frame.acceleration.x(), frame.acceleration.y(), frame.omega, frame.alpha,
                                       parent.heading.x(), parent.heading.y()},
                                      offset.x(), offset.y());
    Frame out;
    out.motion.position = {turn.px, turn.py};
    out.motion.velocity = {turn.vx, turn.vy};
    out.motion.acceleration = {turn.ax, turn.ay};
    out.motion.omega = turn.omega;
    out.heading = {turn.c, turn.s};
    out.gain = turn.gain;
    return out;
  }

  // Member m's frames at s (and s ± h when its followers' θ'' needs them), from its parent's.
  void follower_frames(std::size_t m, double s) {
    const std::size_t r = members_[m];
    std::array<Frame, 3>& own = frames_[m];
    const std::size_t parent = parent_index(r);
    if (parent == 0) {
      own[1] = unit_frame(r, leader_at_s_, s);
      own[0] = unit_frame(r, leader_side_[0], s - h);
      own[2] = unit_frame(r, leader_side_[1], s + h);
      own[1].motion.alpha = central(own[0].motion.omega, own[2].motion.omega);
      if (need_[m] >= 2) {
        own[0].motion.alpha = central(unit_frame(r, leader_ends_[0], (s - h) - h).motion.omega,
                                      unit_frame(r, leader_ends_[1], (s - h) + h).motion.omega);
        own[2].motion.alpha = central(unit_frame(r, leader_ends_[2], (s + h) - h).motion.omega,
                                      unit_frame(r, leader_ends_[3], (s + h) + h).motion.omega);
      }
      return;
    }
    // A member's parent is a member before it (the one before it, for a single robot's ancestors).
    const std::array<Frame, 3>& above = frames_[all_ ? parent - 1 : m - 1];
    own[1] = unit_frame(r, above[1], s);
    own[0] = unit_frame(r, above[0], s - h);
    own[2] = unit_frame(r, above[2], s + h);
    own[1].motion.alpha = central(own[0].motion.omega, own[2].motion.omega);
    if (need_[m] >= 2) {
      // The derivative of the parabola through the three turn rates at its ends: second order, as the centre's.
      const double before = own[0].motion.omega;
      const double at = own[1].motion.omega;
      const double after = own[2].motion.omega;
      own[0].motion.alpha = (-3.0 * before + 4.0 * at - after) / (2.0 * h);
      own[2].motion.alpha = (3.0 * after - 4.0 * at + before) / (2.0 * h);
    }
  }

  [[nodiscard]] static double central(double before, double after) { return (after - before) / (2.0 * h); }

  // Follower r's point in its parent's frame at arc length s, its offset moving when the formation reshapes.
  [[nodiscard]] FrameMotion attach(const Frame& parent, std::size_t r, double s) const {
    const RobotPlan& robot = robots_[r];
    if (robot.schedule.constant()) return attached_point_motion(parent.motion, robot.offset, parent.heading);
    return attached_point_motion(parent.motion, offset_at_arc(leader_.profile(), robot.schedule, s), parent.heading);
  }

  // The robot r follows; a plan's followers all have one.
  [[nodiscard]] std::size_t parent_index(std::size_t r) const { return robots_[r].parent_index.value_or(0); }

  // Where follower r's frames are: by its index among all followers, or among a single robot's ancestors.
  [[nodiscard]] std::size_t slot(std::size_t r) const {
    if (all_) return r - 1;
    return static_cast<std::size_t>(std::find(members_.begin(), members_.end(), r) - members_.begin());
  }

  const LeaderTrajectory& leader_;
  const std::vector<RobotPlan>& robots_;
  double wheel_base_;
  bool all_;
  std::vector<std::size_t> members_;  // the followers whose frames are made, each after its parent
  // What each member's frames are needed for: 0 none (a leaf), 1 its frame at s (its followers'
  // references), 2 also at s ± h (its followers' θ'').
  std::vector<std::uint8_t> need_;
  std::uint8_t leader_need_{0};
  std::vector<std::array<Frame, 3>> frames_;  // by member: at s − h, s, s + h
  ProfileSample leader_sample_;
  Frame leader_at_s_;
  std::array<Frame, 2> leader_side_;  // at s − h, s + h
  std::array<Frame, 4> leader_ends_;  // at (s − h) ∓ h, (s + h) ∓ h
  std::size_t frames_made_{0};
  const ArcLengthSpline* spline_{nullptr};  // a pass's
  std::size_t hint_{0};                     // its piece of the previous query
};

}  // namespace

ObstacleDistance obstacle_distance_at(const Plan& plan, std::size_t robot, double t) {
  if (!plan.obstacles) return {std::numeric_limits<double>::infinity(), ObstacleDistance::kNone};
  const ReferenceState state = reference_at(plan, robot, t);
  return plan.obstacles->nearest({state.x, state.y});
}

ReferenceState reference_at(const Plan& plan, std::size_t robot, double t) {
  const double clamped = std::clamp(t, 0.0, plan.leader.duration());
  ReferenceState state;
  if (robot == 0) {
    state = plan.leader.state_at(clamped);
  } else {
    TreeFrames<> tree(plan.leader, plan.robots, plan.params.robot.wheel_base, robot);
    tree.update(clamped);
    state = tree.reference(robot, clamped);
  }
  state.t = t;
  if (t > plan.leader.duration()) state.accel = 0.0;  // holding at the goal
  return state;
}

FrameMotion frame_motion_at(const Plan& plan, std::size_t robot, double t) {
  TreeFrames<> tree(plan.leader, plan.robots, plan.params.robot.wheel_base, robot, true);
  tree.update(std::max(0.0, t));
  return tree.motion(robot);
}

std::vector<ReferenceState> references_at(const Plan& plan, double t) {
  const double clamped = std::clamp(t, 0.0, plan.leader.duration());
  std::vector<ReferenceState> states(plan.robots.size());
  TreeFrames<> tree(plan.leader, plan.robots, plan.params.robot.wheel_base);
  tree.update(clamped);
  for (std::size_t r = 0; r < states.size(); ++r) {
    states[r] = r == 0 ? plan.leader.state_at(clamped) : tree.reference(r, clamped);
    states[r].t = t;
    if (t > plan.leader.duration()) states[r].accel = 0.0;  // holding at the goal
  }
  return states;
}

PaperSampler::PaperSampler(const Plan& plan) : plan_(plan), velocities_(plan.robots.size()) {}

const std::vector<Eigen::Vector2d>& PaperSampler::positions(std::size_t j) {
  Window& window = windows_[j % windows_.size()];
  if (window.sample != j) {
    window.positions.clear();
    for (const ReferenceState& state : references_at(plan_, plan_.times[j])) {
      window.positions.emplace_back(state.x, state.y);
    }
    window.sample = j;
  }
  return window.positions;
}

const std::vector<PaperVelocity>& PaperSampler::at(std::size_t k) {
  const std::size_t samples = plan_.times.size();
  velocities_.assign(plan_.robots.size(), PaperVelocity{});
  if (k >= samples) return velocities_;
  velocities_[0] = plan_.leader.paper_at(plan_.times[k]);
  if (k == 0 || velocities_.size() < 2) return velocities_;
  const std::vector<Eigen::Vector2d>& here = positions(k);
  const std::vector<Eigen::Vector2d>& before = positions(k - 1);
  const std::vector<Eigen::Vector2d>* next = k + 1 < samples ? &positions(k + 1) : nullptr;
  const std::vector<Eigen::Vector2d>* earlier = !next && k >= 2 ? &positions(k - 2) : nullptr;
  const double wheel_base = plan_.params.robot.wheel_base;
  for (std::size_t r = 1; r < velocities_.size(); ++r) {
    // As paper_velocity_at: eq (22) on successive samples, the circle through three, eq (23)–(25).
    const double v = (here[r] - before[r]).norm() / (plan_.times[k] - plan_.times[k - 1]);
    double curvature = 0.0;
    if (next) {
      curvature = circumcircle_curvature(before[r], here[r], (*next)[r]);
    } else if (earlier) {
      curvature = circumcircle_curvature((*earlier)[r], before[r], here[r]);
    }
    velocities_[r] = paper_wheel_speeds(v, curvature, wheel_base);
  }
  return velocities_;
}

std::vector<FrameMotion> parent_frames_at(const Plan& plan, double t) {
  std::vector<FrameMotion> frames(plan.robots.size());
  TreeFrames<> tree(plan.leader, plan.robots, plan.params.robot.wheel_base);
  tree.update(std::max(0.0, t));
  for (std::size_t r = 1; r < plan.robots.size(); ++r) {
    const std::size_t parent = plan.robots[r].parent_index.value_or(0);
    frames[parent] = tree.motion(parent);
  }
  return frames;
}

class PlanSampler::Tree : public TreeFrames<> {
  using TreeFrames::TreeFrames;
};

PlanSampler::~PlanSampler() = default;

std::size_t PlanSampler::frames() const noexcept { return tree_ ? tree_->frames() : 0; }

PlanSampler::PlanSampler(const Plan& plan) : plan_(plan), cursor_(plan.leader.arc()), references_(plan.robots.size()) {
  if (!plan.flat()) tree_ = std::make_unique<Tree>(plan.leader, plan.robots, plan.params.robot.wheel_base);
}

bool PlanSampler::parent_frames(std::vector<FrameMotion>& frames) const {
  // Beyond the duration at(t) makes the frames at the plan's end, where parent_frames_at's are at rest.
  if (!tree_ || !(last_t_ >= 0.0 && last_t_ <= plan_.leader.duration())) return false;
  frames.assign(plan_.robots.size(), FrameMotion{});
  for (std::size_t r = 1; r < plan_.robots.size(); ++r) {
    const std::size_t parent = plan_.robots[r].parent_index.value_or(0);
    frames[parent] = tree_->motion(parent);
  }
  return true;
}

const std::vector<ReferenceState>& PlanSampler::at(double t) {
  prepare(t);
  fill(0, references_.size());
  return references_;
}

void PlanSampler::prepare(double t) {
  last_t_ = t;
  const double clamped = std::clamp(t, 0.0, plan_.leader.duration());
  leader_ = plan_.leader.sample_at(clamped, cursor_);
  // A tree's robots each make their frame once, from their parent's.
  if (tree_ && references_.size() > 1) tree_->update(clamped);
}

void PlanSampler::fill(std::size_t begin, std::size_t end) {
  const double t = last_t_;
  const double duration = plan_.leader.duration();
  const double clamped = std::clamp(t, 0.0, duration);
  // The leader's frame once for all its followers.
  const FrameMotion& leader = leader_.geometry;
  const Eigen::Vector2d& heading = leader.velocity;  // (cos, sin) of its heading: the unit tangent
  const double wheel_base = plan_.params.robot.wheel_base;
  for (std::size_t r = begin; r < std::min(end, references_.size()); ++r) {
    ReferenceState& reference = references_[r];
    if (r == 0) {
      reference = leader_.state;
    } else if (const RobotPlan& robot = plan_.robots[r]; robot.parent_index.value_or(0) == 0) {
      const FrameMotion point =
          robot.schedule.constant()
              ? attached_point_motion(leader, robot.offset, heading)
              : attached_point_motion(leader, offset_at_arc(plan_.profile(), robot.schedule, leader_.profile.s),
                                      heading);
      reference = reference_from_geometry(clamped, point, leader.heading, heading, leader.omega, leader_.profile.v,
                                          leader_.profile.a, wheel_base);
    } else {
      reference = tree_->reference(r, clamped);
    }
    reference.t = t;
    if (t > duration) reference.accel = 0.0;  // holding at the goal
  }
}

// A plan pass's frames of a tree of followers: TreeFrames<true>'s, made for a whole block of samples at once
// when every robot with followers, and every follower of one, keeps a constant offset. Level by level, a
// robot's frames at the block's samples and stencil points (s − h, s, s + h) are independent of each other, so
// that their square roots and divisions overlap, where sample by sample each waits on its parent's; each
// lane is TreeFrames<true>'s formula (rigid_turn, the same differences of θ'), so the bits are its own.
// A robot's frames are kept until its last follower has read them, in a slot its descendants reuse: a chain
// needs two, whatever its depth. Other trees are sampled by TreeFrames<true>, one sample at a time.
class PassSampler::Tree {
 public:
  Tree(const Plan& plan, const ArcLengthSpline& spline, bool blocks)
      : wheel_base_(plan.params.robot.wheel_base), scalar_(plan.leader, plan.robots, wheel_base_, spline) {
    const std::vector<RobotPlan>& robots = plan.robots;
    const std::size_t count = robots.size();
    const auto parent_of = [&](std::size_t r) { return robots[r].parent_index.value_or(0); };
    // As TreeFrames: 1 when a robot's frame at s is read by its followers, 2 when at s ± h too.
    std::vector<std::uint8_t> need(count, 0);
    for (std::size_t r = count; r-- > 1;) {
      const std::size_t parent = parent_of(r);
      if (parent != 0) need[parent] = std::max<std::uint8_t>(need[parent], need[r] >= 1 ? 2 : 1);
    }
    std::vector<std::size_t> last_child(count, 0);
    for (std::size_t r = 1; r < count; ++r) last_child[parent_of(r)] = r;
    batched_ = blocks;
    std::uint8_t leader_need = 0;
    frames_per_sample_ = 0;
    for (std::size_t r = 1; r < count; ++r) {
      const bool framed = need[r] >= 1;
      if ((framed || parent_of(r) != 0) && !robots[r].schedule.constant()) batched_ = false;
      if (framed && parent_of(r) == 0) leader_need = std::max(leader_need, need[r]);
      if (framed) frames_per_sample_ += parent_of(r) == 0 ? stencil_points(need[r]) : 3;
    }
    leader_need_ = leader_need;
    frames_per_sample_ += kLeaderFrameWeight * (leader_need == 0 ? 1 : stencil_points(leader_need));
    if (!batched_) return;
    output_of_.assign(count, kNone);
    std::vector<std::size_t> slot_of(count, kNone);
    std::vector<std::size_t> free;
    std::size_t slots = 0;
    for (std::size_t r = 1; r < count; ++r) {
      const std::size_t parent = parent_of(r);
      if (need[r] == 0 && parent == 0) continue;  // the pass's closed form in the leader's frame
      Step step{r, parent == 0 ? kNone : slot_of[parent], kNone, kNone, need[r], robots[r].offset.x(),
                robots[r].offset.y()};
      if (need[r] >= 1) {
        if (free.empty()) free.push_back(slots++);
        step.slot = slot_of[r] = free.back();
        free.pop_back();
      }
      if (parent != 0) step.output = output_of_[r] = outputs_++;
      steps_.push_back(step);
      if (parent != 0 && last_child[parent] == r) free.push_back(slot_of[parent]);
    }
    slots_.resize(slots);
    states_.resize(outputs_ * kBlock);
  }

  [[nodiscard]] bool batched() const noexcept { return batched_; }

  /// Every tree robot's state at the block's samples: its leader's arc lengths s and speeds v.
  void fill(const LeaderTrajectory& leader, const ArcLengthSpline& spline, const Block& block, std::size_t count) {
    constexpr double h = kTreeStep;
    // The leader's frames at s − h, s, s + h, (s − h) ∓ h and (s + h) ∓ h, as TreeFrames<true>::update makes them.
    const std::size_t points = stencil_points(leader_need_);
    for (std::size_t j = 0; j < count; ++j) {
      const double s = block.s[j];
      const std::array<double, 7> at{s - h, s, s + h, (s - h) - h, (s - h) + h, (s + h) - h, (s + h) + h};
      for (std::size_t p = 0; p < points; ++p) {
        leader_.put(p * kBlock + j, pass_geometry(leader, spline, at[p], hint_));
      }
    }
    for (const Step& step : steps_) {
      const auto turn = [&](const auto& in, std::size_t from, auto& out, std::size_t to) {
        turn_lanes(&in, from, &out, to, count, step.ox, step.oy);
      };
      if (step.slot == kNone) {
        // A leaf: its state from its parent's frame at s.
        const Lanes<3>& parent = slots_[step.parent_slot];
        emit_states(step, [&](std::size_t j) { return rigid_turn(parent.get(kBlock + j), step.ox, step.oy); }, block,
                    count);
        continue;
      }
      Lanes<3>& own = slots_[step.slot];
      if (step.parent_slot == kNone) {
        for (std::size_t p = 0; p < 3; ++p) turn(leader_, p, own, p);
        set_central(own, count);
        if (step.need >= 2) {
          for (std::size_t p = 0; p < 4; ++p) turn(leader_, 3 + p, ends_, p);
          for (std::size_t j = 0; j < count; ++j) {
            own.alpha[j] = central(ends_.omega[j], ends_.omega[kBlock + j]);
            own.alpha[2 * kBlock + j] = central(ends_.omega[2 * kBlock + j], ends_.omega[3 * kBlock + j]);
          }
        }
      } else {
        const Lanes<3>& parent = slots_[step.parent_slot];
        for (std::size_t p = 0; p < 3; ++p) turn(parent, p, own, p);
        set_central(own, count);
        if (step.need >= 2) {
          // The derivative of the parabola through the three turn rates at its ends: second order, as the centre's.
          for (std::size_t j = 0; j < count; ++j) {
            const double before = own.omega[j];
            const double at = own.omega[kBlock + j];
            const double after = own.omega[2 * kBlock + j];
            own.alpha[j] = (-3.0 * before + 4.0 * at - after) / (2.0 * h);
            own.alpha[2 * kBlock + j] = (3.0 * after - 4.0 * at + before) / (2.0 * h);
          }
        }
      }
      if (step.output != kNone) emit_states(step, [&](std::size_t j) { return own.turn_at(kBlock + j); }, block, count);
    }
  }

  /// A tree robot's state at sample j of the block made by fill.
  [[nodiscard]] const RigidState& state(std::size_t r, std::size_t j) const { return states_[output_of_[r] * kBlock + j]; }

  /// TreeFrames<true>, for the trees fill does not batch.
  [[nodiscard]] TreeFrames<true>& scalar() noexcept { return scalar_; }

  /// The frames one sample makes, as TreeFrames<true>::update counts them.
  [[nodiscard]] std::size_t frames_per_sample() const noexcept { return frames_per_sample_; }

  /// The frames counted so far.
  [[nodiscard]] std::size_t frames() const noexcept { return batched_ ? frames_made_ : scalar_.frames(); }
  void count_sample() noexcept { frames_made_ += frames_per_sample_; }

 private:
  static constexpr std::size_t kNone = static_cast<std::size_t>(-1);

  // The arc lengths a robot's frame is made at: s and s ± h when its followers read it at s (need 1), and
  // (s ± h) ± h too when they read it at s ± h (need 2), for its θ'' there.
  [[nodiscard]] static constexpr std::size_t stencil_points(std::uint8_t need) noexcept { return need >= 2 ? 7 : 3; }

  // Frames at kPoints stencil points by the block's samples (point·kBlock + sample), field by field.
  template <std::size_t kPoints>
  struct Lanes {
    std::array<double, kPoints * kBlock> px{}, py{}, vx{}, vy{}, ax{}, ay{}, omega{}, alpha{}, c{}, s{}, gain{};
    [[nodiscard]] RigidFrame get(std::size_t i) const {
      return {px[i], py[i], vx[i], vy[i], ax[i], ay[i], omega[i], alpha[i], c[i], s[i]};
    }
    [[nodiscard]] RigidTurn turn_at(std::size_t i) const {
      return {px[i], py[i], vx[i], vy[i], ax[i], ay[i], omega[i], c[i], s[i], gain[i]};
    }
    void put(std::size_t i, const RigidTurn& turn) {
      px[i] = turn.px;
      py[i] = turn.py;
      vx[i] = turn.vx;
      vy[i] = turn.vy;
      ax[i] = turn.ax;
      ay[i] = turn.ay;
      omega[i] = turn.omega;
      c[i] = turn.c;
      s[i] = turn.s;
      gain[i] = turn.gain;
    }
    // The leader's frame: its heading's (cos, sin) the unit tangent, as TreeFrames<true>::geometry's.
    void put(std::size_t i, const FrameMotion& motion) {
      put(i, RigidTurn{motion.position.x(), motion.position.y(), motion.velocity.x(), motion.velocity.y(),
                       motion.acceleration.x(), motion.acceleration.y(), motion.omega, motion.velocity.x(),
                       motion.velocity.y(), 0.0});
      alpha[i] = motion.alpha;
    }
  };

  // One robot of the tree, in plan order: where its parent's frames are (none: the leader's), where its own go
  // (none: a leaf), where its states go (none: a follower of the leader, whose state the pass makes).
  struct Step {
    std::size_t robot, parent_slot, slot, output;
    std::uint8_t need;
    double ox, oy;
  };

  [[nodiscard]] static double central(double before, double after) { return (after - before) / (2.0 * kTreeStep); }

  // rigid_turn at each sample of one stencil point; the lanes do not overlap, so that the loop is vectorised,
  // as wide as the processor found at run time allows (plan.cpp fuses no a·b + c: the same bits on each).
  template <std::size_t kIn, std::size_t kOut>
  [[gnu::target_clones("avx512f", "avx2", "default")]] static void turn_lanes(const Lanes<kIn>* __restrict in, std::size_t from, Lanes<kOut>* __restrict out, std::size_t to,
                         std::size_t count, double ox, double oy) {
    for (std::size_t j = 0; j < count; ++j) out->put(to * kBlock + j, rigid_turn(in->get(from * kBlock + j), ox, oy));
  }

  // θ'' at s: the central difference of θ' at s ± h.
  static void set_central(Lanes<3>& own, std::size_t count) {
    for (std::size_t j = 0; j < count; ++j) own.alpha[kBlock + j] = central(own.omega[j], own.omega[2 * kBlock + j]);
  }

  // TreeFrames<true>::reference's state from the robot's frame at s (`frame_at(j)`): v = gain·v_leader, ω = v_leader·θ'.
  template <typename FrameAt>
  void emit_states(const Step& step, const FrameAt& frame_at, const Block& block, std::size_t count) {
    RigidState* out = &states_[step.output * kBlock];
    for (std::size_t j = 0; j < count; ++j) {
      const RigidTurn frame = frame_at(j);
      const double v = block.v[j];
      const double speed = frame.gain * v;
      const double omega = v * frame.omega;
      // wheel_speeds' formula.
      out[j] = {frame.px, frame.py, speed, omega, speed - 0.5 * omega * wheel_base_, speed + 0.5 * omega * wheel_base_};
    }
  }

  double wheel_base_;
  TreeFrames<true> scalar_;
  bool batched_{false};
  std::uint8_t leader_need_{0};
  std::size_t frames_per_sample_{0};
  std::size_t frames_made_{0};
  std::vector<Step> steps_;
  std::vector<std::size_t> output_of_;  // by robot: its states' index, kNone for the leader and its followers
  std::size_t outputs_{0};
  std::vector<Lanes<3>> slots_;
  std::vector<RigidState> states_;  // by output, then sample of the block
  Lanes<7> leader_;
  Lanes<4> ends_;  // a follower of the leader at (s − h) ∓ h and (s + h) ∓ h, for θ'' at s ± h
  std::size_t hint_{0};
};

PassSampler::~PassSampler() = default;

std::size_t PassSampler::frames() const noexcept { return tree_ ? tree_->frames() : 0; }

PassSampler::PassSampler(const Plan& plan, bool block_trees)
    : plan_(plan), spline_(plan.leader.arc()), states_(plan.robots.size()), kinds_(plan.robots.size(), Kind::rigid) {
  for (std::size_t r = 1; r < plan.robots.size(); ++r) {
    const RobotPlan& robot = plan.robots[r];
    if (robot.parent_index.value_or(0) != 0) {
      kinds_[r] = Kind::tree;
    } else if (!robot.schedule.constant()) {
      kinds_[r] = Kind::moving;
    } else {
      rigid_.push_back(r);
    }
  }
  rigid_states_.resize(rigid_.size() * kBlock);
  for (const PolynomialSegment& segment : plan.leader.arc().path().segments()) {
    // k!/(k − order)!·c_k, as PolynomialSegment::derivative weighs them.
    constexpr double kFactors[4][6]{{1, 1, 1, 1, 1, 1}, {0, 1, 2, 3, 4, 5}, {0, 0, 2, 6, 12, 20}, {0, 0, 0, 6, 24, 60}};
    Derivatives d;
    for (auto& order : d) order.fill(Eigen::Vector2d::Zero());
    for (std::size_t order = 0; order < 4; ++order) {
      for (std::size_t k = order; k < 6; ++k) d[order][k] = kFactors[order][k] * segment.coefficients[k];
    }
    derivatives_.push_back(d);
    for (int k = 5; k > degree_; --k) {
      if (segment.coefficients[static_cast<std::size_t>(k)] != Eigen::Vector2d::Zero()) degree_ = k;
    }
  }
  if (std::find(kinds_.begin(), kinds_.end(), Kind::tree) != kinds_.end()) {
    tree_ = std::make_unique<Tree>(plan, spline_, block_trees);
  }
}

template <int kDegree>
void PassSampler::points(const std::array<double, kBlock>& u, std::size_t count) {
  Block& b = block_;
  for (std::size_t j = 0; j < count; ++j) {
    // Path::evaluate's Horner sums on the differentiated coefficients, made once, from the path's highest
    // power (its higher coefficients are zero): the same bits.
    const std::size_t index = std::min(static_cast<std::size_t>(u[j]), derivatives_.size() - 1);
    const double local = u[j] - static_cast<double>(index);
    const Derivatives& d = derivatives_[index];
    constexpr auto top = static_cast<std::size_t>(kDegree);
    Eigen::Vector2d p = d[0][top];
    Eigen::Vector2d d1 = d[1][top];
    Eigen::Vector2d d2 = d[2][top];
    Eigen::Vector2d d3 = d[3][top];
    for (std::size_t k = top; k-- > 0;) {
      p = p * local + d[0][k];
      if (k >= 1) d1 = d1 * local + d[1][k];
      if (k >= 2) d2 = d2 * local + d[2][k];
      if (k >= 3) d3 = d3 * local + d[3][k];
    }
    b.x[j] = p.x();
    b.y[j] = p.y();
    b.d1x[j] = d1.x();
    b.d1y[j] = d1.y();
    b.d2x[j] = d2.x();
    b.d2y[j] = d2.y();
    b.d3x[j] = d3.x();
    b.d3y[j] = d3.y();
  }
}

template <typename TimeOf>
void PassSampler::fill(std::size_t count, const TimeOf& time_of) {
  Block& b = block_;
  count_ = count;
  const double duration = plan_.leader.duration();
  const double length = plan_.leader.arc().length();
  const Path& path = plan_.leader.arc().path();
  // Sample by sample what calls out (the profile, the spline, the path's polynomial); then each formula over
  // the whole block, so that the samples' chains of dependent operations (a square root, a division) overlap.
  for (std::size_t j = 0; j < count; ++j) {
    b.t[j] = time_of(j);
    b.clamped[j] = std::clamp(b.t[j], 0.0, duration);
    const ProfileSample sample = plan_.profile().at(b.clamped[j]);
    b.s[j] = sample.s;
    b.v[j] = sample.v;
    b.a[j] = sample.a;
  }
  std::array<double, kBlock> u{};
  for (std::size_t j = 0; j < count; ++j) u[j] = std::clamp(spline_.parameter_at(b.s[j], hint_), 0.0, path.parameter_end());
  if (degree_ <= 3) {
    points<3>(u, count);
  } else {
    points<5>(u, count);
  }
  // path_frame's formulas.
  for (std::size_t j = 0; j < count; ++j) {
    const double speed = std::sqrt(b.d1x[j] * b.d1x[j] + b.d1y[j] * b.d1y[j]);
    const bool moving = speed > 0.0;
    const double inverse = 1.0 / speed;
    const double inverse3 = inverse * inverse * inverse;
    const double bend = b.d1x[j] * b.d2y[j] - b.d1y[j] * b.d2x[j];
    const double twist = b.d1x[j] * b.d3y[j] - b.d1y[j] * b.d3x[j];
    const double along = b.d1x[j] * b.d2x[j] + b.d1y[j] * b.d2y[j];
    b.fx[j] = b.x[j];
    b.fy[j] = b.y[j];
    b.tx[j] = moving ? inverse * b.d1x[j] : 1.0;
    b.ty[j] = moving ? inverse * b.d1y[j] : 0.0;
    b.kappa[j] = moving ? bend * inverse3 : 0.0;
    b.kappa_rate[j] = moving ? (twist - 3.0 * bend * along * inverse * inverse) * inverse3 * inverse : 0.0;
    b.curvature[j] = b.kappa[j];
  }
  for (std::size_t j = 0; j < count; ++j) {
    // The leader's reference: ω = v·κ and wheel_speeds' formula.
    b.omega[j] = b.v[j] * b.curvature[j];
    b.v_left[j] = b.v[j] - 0.5 * b.omega[j] * plan_.params.robot.wheel_base;
    b.v_right[j] = b.v[j] + 0.5 * b.omega[j] * plan_.params.robot.wheel_base;
  }
  for (std::size_t j = 0; j < count; ++j) {
    if (b.s[j] >= 0.0 && b.s[j] <= length) continue;
    // As LeaderTrajectory::sample_at: the reference at the clamped u, the frame continued beyond the path's ends.
    const FrameMotion beyond = plan_.leader.geometry_at(b.s[j]);
    b.fx[j] = beyond.position.x();
    b.fy[j] = beyond.position.y();
    b.tx[j] = beyond.velocity.x();
    b.ty[j] = beyond.velocity.y();
    b.kappa[j] = beyond.omega;
    b.kappa_rate[j] = beyond.alpha;
  }
  const double wheel_base = plan_.params.robot.wheel_base;
  for (std::size_t i = 0; i < rigid_.size(); ++i) {
    // attached_point_motion and turn_from_geometry in the leader's frame (x along the tangent, y along the
    // normal), where the arm is the offset itself: p' = (1 − κ·o_y, κ·o_x) and
    // p'' = (−κ'·o_y − κ²·o_x, κ + κ'·o_x − κ²·o_y); |p'| and p' × p'' do not depend on the frame.
    const Eigen::Vector2d& offset = plan_.robots[rigid_[i]].offset;
    const double ox = offset.x();
    const double oy = offset.y();
    RigidState* out = &rigid_states_[i * kBlock];
    for (std::size_t j = 0; j < count; ++j) {
      const double kappa = b.kappa[j];
      const double d1x = 1.0 - kappa * oy;
      const double d1y = kappa * ox;
      const double d2x = -b.kappa_rate[j] * oy - kappa * kappa * ox;
      const double d2y = kappa + b.kappa_rate[j] * ox - kappa * kappa * oy;
      const double gain2 = d1x * d1x + d1y * d1y;
      const double gain = std::sqrt(gain2);
      // At the frame's centre of rotation, as turn_from_geometry's rest: no speed, the frame's turn.
      const bool moving = gain > kPassRestGain;
      const double speed = moving ? (d1x >= 0.0 ? gain : -gain) * b.v[j] : 0.0;
      const double omega = b.v[j] * (moving ? (d1x * d2y - d1y * d2x) / gain2 : kappa);
      out[j].x = b.fx[j] + ox * b.tx[j] - oy * b.ty[j];
      out[j].y = b.fy[j] + ox * b.ty[j] + oy * b.tx[j];
      out[j].v = speed;
      out[j].omega = omega;
      // wheel_speeds' formula.
      out[j].v_left = speed - 0.5 * omega * wheel_base;
      out[j].v_right = speed + 0.5 * omega * wheel_base;
    }
  }
  if (tree_ && tree_->batched()) tree_->fill(plan_.leader, spline_, b, count);
}

const std::vector<ReferenceState>& PassSampler::at(double t) {
  first_ = std::numeric_limits<std::size_t>::max();
  fill(1, [t](std::size_t) { return t; });
  return emit(0);
}

const std::vector<ReferenceState>& PassSampler::sample(std::size_t k) {
  if (!(k >= first_ && k - first_ < count_)) {
    first_ = k;
    fill(std::min(kBlock, plan_.times.size() - k), [&](std::size_t j) { return plan_.times[k + j]; });
  }
  return emit(k - first_);
}

const std::vector<ReferenceState>& PassSampler::emit(std::size_t j) {
  const Block& b = block_;
  const double t = b.t[j];
  const double v = b.v[j];
  const double wheel_base = plan_.params.robot.wheel_base;
  const auto put = [&](ReferenceState& state, double x, double y, double speed, double omega) {
    state.t = t;
    state.x = x;
    state.y = y;
    state.v = speed;
    state.omega = omega;
    const WheelSpeeds wheels = wheel_speeds(speed, omega, wheel_base);
    state.v_left = wheels.left;
    state.v_right = wheels.right;
  };
  // A rigid follower's or a batched tree's state, its wheel speeds made where the block was.
  const auto put_rigid = [t](ReferenceState& state, const RigidState& rigid) {
    state.t = t;
    state.x = rigid.x;
    state.y = rigid.y;
    state.v = rigid.v;
    state.omega = rigid.omega;
    state.v_left = rigid.v_left;
    state.v_right = rigid.v_right;
  };
  ReferenceState& leader_state = states_[0];
  leader_state.t = t;
  leader_state.x = b.x[j];
  leader_state.y = b.y[j];
  leader_state.v = v;
  leader_state.omega = b.omega[j];
  leader_state.v_left = b.v_left[j];
  leader_state.v_right = b.v_right[j];
  for (std::size_t i = 0; i < rigid_.size(); ++i) put_rigid(states_[rigid_[i]], rigid_states_[i * kBlock + j]);
  if (rigid_.size() + 1 == states_.size()) return states_;
  FrameMotion leader;
  leader.position = {b.fx[j], b.fy[j]};
  leader.velocity = {b.tx[j], b.ty[j]};
  leader.acceleration = b.kappa[j] * Eigen::Vector2d(-b.ty[j], b.tx[j]);
  leader.omega = b.kappa[j];
  leader.alpha = b.kappa_rate[j];
  const bool batched = tree_ && tree_->batched();
  if (tree_ && batched) tree_->count_sample();
  if (tree_ && !batched) tree_->scalar().update(b.clamped[j]);
  for (std::size_t r = 1; r < states_.size(); ++r) {
    if (kinds_[r] == Kind::moving) {
      const FrameMotion at = attached_point_motion(
          leader, offset_at_arc(plan_.profile(), plan_.robots[r].schedule, b.s[j]), leader.velocity);
      const GeometryTurn unit = turn_from_geometry(at, leader.velocity, leader.omega);
      put(states_[r], at.position.x(), at.position.y(), unit.gain * v, v * unit.turn);
    } else if (kinds_[r] == Kind::tree && batched) {
      put_rigid(states_[r], tree_->state(r, j));
    } else if (kinds_[r] == Kind::tree) {
      states_[r] = tree_->scalar().reference(r, b.clamped[j]);
      states_[r].t = t;
    }
  }
  return states_;
}

PaperVelocity paper_velocity_at(const Plan& plan, std::size_t robot, std::size_t k) {
  if (robot == 0) return plan.leader.paper_at(plan.times[k]);
  const std::size_t samples = plan.times.size();
  if (k == 0 || k >= samples) return {};
  const auto position = [&](std::size_t j) {
    const ReferenceState state = reference_at(plan, robot, plan.times[j]);
    return Eigen::Vector2d(state.x, state.y);
  };
  const Eigen::Vector2d here = position(k);
  const Eigen::Vector2d before = position(k - 1);
  const double v = (here - before).norm() / (plan.times[k] - plan.times[k - 1]);  // eq (22) on successive samples
  double curvature = 0.0;
  if (k + 1 < samples) {
    curvature = circumcircle_curvature(before, here, position(k + 1));
  } else if (k >= 2) {
    curvature = circumcircle_curvature(position(k - 2), before, here);
  }
  return paper_wheel_speeds(v, curvature, plan.params.robot.wheel_base);  // eq (23)–(25)
}

namespace {

// Whether a robot sits still in the leader's frame: one of its own followers, at a constant offset.
bool rides_leader_frame(const RobotPlan& robot) {
  return robot.parent_index.value_or(0) == 0 && robot.schedule.constant();
}

// The closest approach so far of any two robots, sample by sample; of equal distances the pair first in
// plan order wins, and of its equal distances the first time. The leader and its own followers ride one
// rigid frame, so their distances never change: after the first sample only pairs with another robot
// (a tree's inner followers and theirs) are looked at. `frames_rigid` (a plan pass) also takes every robot
// with its followers at constant offsets for one rigid frame: a robot and its parent, or two followers of one
// parent, are then looked at on the first sample alone.
// After the first sample the pairs looked at are a list of those within the closest distance so far plus a
// margin (a Verlet list, as NeighborPairs keeps), made again once some robot has moved more than half the
// margin relative to the leader since (distances do not change when the formation moves as one); a pair is
// measured (std::hypot, as PointPair) only where its squared distance can be within the closest so far.
class ClosestTracker {
 public:
  explicit ClosestTracker(const std::vector<RobotPlan>& robots, bool frames_rigid = false)
      : positions_(robots.size()), rigid_(robots.size()), parent_(robots.size(), 0), constant_(robots.size()) {
    for (std::size_t r = 0; r < robots.size(); ++r) {
      rigid_[r] = rides_leader_frame(robots[r]);
      parent_[r] = robots[r].parent_index.value_or(0);
      constant_[r] = r != 0 && robots[r].schedule.constant();
    }
    all_rigid_ = std::all_of(rigid_.begin(), rigid_.end(), [](bool rigid) { return rigid; });
    frames_rigid_ = frames_rigid;
  }

  void add(const std::vector<ReferenceState>& references) {
    if (references.size() < 2) return;
    const bool first = !started_;
    if (!first && all_rigid_) return;
    for (std::size_t r = 0; r < references.size(); ++r) positions_[r] = {references[r].x, references[r].y};
    if (first) {
      // The first sample's closest distance sizes the margin: later ones can only be closer to count.
      radius_ = min_pair_distance(positions_);
      margin_ = std::isfinite(radius_) && radius_ > 0.0 ? 0.25 * radius_ : kMinMargin;
      started_ = true;
      std::vector<PointPair> pairs;  // NeighborPairs, which also gives the coincident pairs of a radius 0
      NeighborPairs(margin_).within(positions_, radius_, pairs);
      for (const PointPair& pair : pairs) consider(pair, references[0].t);
      rebuild();
      return;
    }
    if (moved_too_far()) rebuild();
    const double bound = best_ ? best_->distance : radius_;
    // hypot and the square root of the squared sum differ by an ulp or two: a hair of slack keeps every pair
    // hypot would keep.
    const double bound_squared = bound * bound * (1.0 + 1e-12);
    for (const auto& [a, b] : candidates_) {
      const double dx = positions_[a].x() - positions_[b].x();
      const double dy = positions_[a].y() - positions_[b].y();
      if (dx * dx + dy * dy > bound_squared) continue;
      consider({a, b, std::hypot(dx, dy)}, references[0].t);
    }
  }

  [[nodiscard]] Separation result(const std::vector<RobotPlan>& robots) const {
    if (!best_) return {"", "", 0.0, std::numeric_limits<double>::infinity()};
    return {robots[best_->a].name, robots[best_->b].name, time_, best_->distance};
  }

 private:
  static constexpr double kMinMargin = 1e-3;  // m, for robots that start on top of each other

  void consider(const PointPair& pair, double t) {
    if (!best_ || pair.distance < best_->distance ||
        (pair.distance == best_->distance && std::pair{pair.a, pair.b} < std::pair{best_->a, best_->b})) {
      best_ = pair;
      time_ = t;
    }
  }

  // Pairs whose distance can change: not both in the leader's frame (nor, for a pass, a robot and its parent
  // or two followers of one parent, at constant offsets).
  [[nodiscard]] bool changes(std::size_t a, std::size_t b) const {
    if (rigid_[a] && rigid_[b]) return false;
    if (!frames_rigid_) return true;
    const bool parent_child = (parent_[b] == a && constant_[b]) || (parent_[a] == b && constant_[a]);
    const bool siblings = a != 0 && b != 0 && parent_[a] == parent_[b] && constant_[a] && constant_[b];
    return !(parent_child || siblings);
  }

  void rebuild() {
    const double bound = best_ ? best_->distance : radius_;
    candidates_.clear();
    for (const PointPair& pair : pairs_within(positions_, bound + margin_)) {
      if (changes(pair.a, pair.b)) candidates_.emplace_back(pair.a, pair.b);
    }
    anchors_.resize(positions_.size());
    for (std::size_t r = 0; r < positions_.size(); ++r) anchors_[r] = positions_[r] - positions_[0];
  }

  // Whether a robot has moved more than half the margin relative to the leader since the last rebuild (less a
  // hair, for rounding): a pair off the list may then be within the closest distance.
  [[nodiscard]] bool moved_too_far() const {
    const double limit = 0.5 * margin_ * (1.0 - 1e-9);
    const double limit_squared = limit * limit;
    for (std::size_t r = 1; r < positions_.size(); ++r) {
      const Eigen::Vector2d shift = positions_[r] - positions_[0] - anchors_[r];
      if (!(shift.squaredNorm() <= limit_squared)) return true;
    }
    return false;
  }

  std::vector<Eigen::Vector2d> positions_;
  std::vector<bool> rigid_;
  std::vector<std::size_t> parent_;
  std::vector<bool> constant_;  // a follower at a constant offset in its parent's frame
  bool all_rigid_{false};
  bool frames_rigid_{false};
  bool started_{false};
  double radius_{0.0};
  double margin_{kMinMargin};
  std::vector<std::pair<std::size_t, std::size_t>> candidates_;
  std::vector<Eigen::Vector2d> anchors_;  // positions relative to the leader at the last rebuild
  std::optional<PointPair> best_;
  double time_{0.0};
};

// The leader's speed limit at knots in s and acceleration limit over the cells between them.
struct LeaderLimits {
  std::vector<double> grid;   ///< m, the knots
  std::vector<double> speed;  ///< m/s at each knot
  std::vector<double> accel;  ///< m/s² over each cell
};

// What limits the leader's motion at one plan sample, for the wheels of every robot. A wheel's speed is
// v·g(s) and its acceleration a·g(s) + v²·h(s), where v and a are the leader's and g, h depend on the
// path alone (the formation is rigid in the leader's frame); g and h are read off the sampled plan.
// Every wheel then satisfies |a|·G + v²·H ≤ max_wheel_accel with G, H the largest |g|, |h| at s.
struct WheelLoad {
  double speed_ratio{0.0};  ///< worst |wheel speed| / max_wheel_speed
  double accel_ratio{0.0};  ///< worst |wheel acceleration| / max_wheel_accel
  double gain{0.0};         ///< G, dimensionless
  double curve{0.0};        ///< H, 1/m
};

// The wheel load at a sample, from every robot's reference there (`now`) and at the sample before.
WheelLoad wheel_load(const RobotParams& limits, const std::vector<ReferenceState>& before,
                     const std::vector<ReferenceState>& now) {
  const ReferenceState& leader = now[0];
  const double dt = leader.t - before[0].t;
  const auto rate = [dt](double from, double to) { return dt > 0.0 ? (to - from) / dt : 0.0; };
  // The leader's acceleration as the wheels' finite differences see it.
  const double leader_accel = rate(before[0].v, leader.v);
  WheelLoad load;
  for (std::size_t r = 0; r < now.size(); ++r) {
    const ReferenceState& state = now[r];
    for (const auto& [speed, accel] : {std::pair{state.v_left, rate(before[r].v_left, state.v_left)},
                                       std::pair{state.v_right, rate(before[r].v_right, state.v_right)}}) {
      load.speed_ratio = std::max(load.speed_ratio, std::abs(speed) / limits.max_wheel_speed);
      load.accel_ratio = std::max(load.accel_ratio, std::abs(accel) / limits.max_wheel_accel);
      const double g = speed / leader.v;
      load.gain = std::max(load.gain, std::abs(g));
      load.curve = std::max(load.curve, std::abs(accel - leader_accel * g) / (leader.v * leader.v));
    }
  }
  return load;
}

constexpr double kMaxClosestPairs = 1e6;  // candidates of the closest approach: 24 MB

constexpr double kScalingMargin = 0.97;  // aim a little below each limit so that the re-plan lands inside it

// Lowers `limits` over the knots that the sample at leader arc length `s` spans from `cell_start`, where
// its wheels need it (`load`), given the limits the plan was made with (`planned`). Returns whether the
// sample overloads a wheel. At the sample the acceleration is capped at (max_wheel_accel − v²·H)/G, so
// that the budget the curve leaves is not exceeded wherever the leader speeds up or slows down; where the
// curve alone takes most of the budget, the speed is lowered until it takes half.
bool lower_limits_at(const Plan& plan, const WheelLoad& load, double leader_v, double s, double cell_start,
                     const LeaderLimits& planned, LeaderLimits& limits) {
  const double length = plan.leader.arc().length();
  const std::size_t knots = limits.grid.size();
  const double budget = kScalingMargin * plan.params.robot.max_wheel_accel;
  const bool over = load.speed_ratio > 1.0 || load.accel_ratio > 1.0;
  // The knots from the previous sample's distance to this one's (the finite difference spans them),
  // widened by one on each side.
  const auto knot_at = [&](double distance) { return distance / length * static_cast<double>(knots - 1); };
  const auto first = static_cast<std::size_t>(std::max(0.0, std::floor(knot_at(cell_start)) - 1.0));
  const auto last = std::min(knots - 1, static_cast<std::size_t>(std::ceil(knot_at(s)) + 1.0));
  double speed = leader_v;
  if (load.speed_ratio > 1.0) speed = std::min(speed, kScalingMargin * leader_v / load.speed_ratio);
  if (over && speed * speed * load.curve > 0.5 * budget) speed = std::min(speed, std::sqrt(0.5 * budget / load.curve));
  const double room = budget - speed * speed * load.curve;
  bool tighter = false;  // than the limits this plan was made with
  if (over && speed < leader_v) {
    for (std::size_t j = first; j <= last; ++j) {
      limits.speed[j] = std::min(limits.speed[j], speed);
      tighter = tighter || speed < planned.speed[j];
    }
  }
  if (room > 0.0 && load.gain > 0.0) {
    for (std::size_t j = first; j < last; ++j) {
      limits.accel[j] = std::min(limits.accel[j], room / load.gain);
      tighter = tighter || room / load.gain < planned.accel[j];
    }
  }
  // An overload despite limits as tight as these (the samples do not resolve what causes it): slow down
  // a little more there, so that every re-plan changes something.
  if (over && !tighter) {
    for (std::size_t j = first; j <= last; ++j) limits.speed[j] = std::min(limits.speed[j], kScalingMargin * leader_v);
  }
  return over;
}

// One pass over every sample of the plan, in O(robots) memory: each robot's speeds and violations, the
// closest approach and, when `limits` is given, the limits that time scaling would lower (lower_limits_at);
// returns whether any sample overloads a wheel.
const std::vector<ReferenceState>& sample_of(PlanSampler& sampler, const Plan& plan, std::size_t k) {
  return sampler.at(plan.times[k]);
}
const std::vector<ReferenceState>& sample_of(PassSampler& sampler, const Plan&, std::size_t k) {
  return sampler.sample(k);
}

template <typename Sampler>
bool evaluate_with(Plan& plan, LeaderLimits* limits, const PlanProgress& progress, double& work) {
  const std::size_t robots = plan.robots.size();
  std::vector<ViolationTracker> trackers(robots, ViolationTracker(plan.params.robot));
  for (RobotPlan& robot : plan.robots) robot.max_speed = robot.max_wheel_speed = 0.0;
  ClosestTracker closest(plan.robots, std::is_same_v<Sampler, PassSampler>);
  std::vector<ClearanceWatch> clearances;
  if (plan.obstacles) {
    clearances.assign(robots, ClearanceWatch(plan.params.robot.radius + plan.params.robot.clearance));
  }
  Sampler sampler(plan);
  std::optional<PlanSampler> first;
  // The limits this plan was made with: a breach despite them needs more than them.
  const LeaderLimits planned = limits ? *limits : LeaderLimits{};
  std::vector<ReferenceState> before;
  double previous_s = 0.0;
  bool any_over = false;
  const std::size_t progress_every = std::max<std::size_t>(1, plan.times.size() / 100);
  for (std::size_t k = 0; k < plan.times.size(); ++k) {
    if (progress && k % progress_every == 0) {
      progress(static_cast<double>(k) / static_cast<double>(plan.times.size()), work);
    }
    // The work done, counted as plan_pass_units counts it beforehand: the frames as the evaluator made them.
    const std::size_t frames_before = sampler.frames();
    const std::vector<ReferenceState>* sampled = &sample_of(sampler, plan, k);
    if constexpr (std::is_same_v<Sampler, PassSampler>) {
      // The first sample exactly: a rigid formation's closest approach is read there alone, so that of its
      // pairs at equal distances the one named is the exact references' first.
      if (k == 0) sampled = &first.emplace(plan).at(plan.times[0]);
    }
    const std::vector<ReferenceState>& now = *sampled;
    work += plan_pass_units(1.0, robots, sampler.frames() - frames_before, limits != nullptr);
    for (std::size_t r = 0; r < robots; ++r) {
      const ReferenceState& state = now[r];
      RobotPlan& robot = plan.robots[r];
      robot.max_speed = std::max(robot.max_speed, std::abs(state.v));
      robot.max_wheel_speed = std::max({robot.max_wheel_speed, std::abs(state.v_left), std::abs(state.v_right)});
      trackers[r].add(state);
    }
    if (plan.obstacles) {
      for (std::size_t r = 0; r < robots; ++r) clearances[r].add(*plan.obstacles, now[r].t, {now[r].x, now[r].y});
    }
    closest.add(now);
    if (limits && k > 0) {
      const double cell_start = previous_s;
      previous_s = plan.profile().at(plan.times[k]).s;
      if (now[0].v >= 1e-6) {
        const WheelLoad load = wheel_load(plan.params.robot, before, now);
        any_over = lower_limits_at(plan, load, now[0].v, previous_s, cell_start, planned, *limits) || any_over;
      }
    }
    if (limits) before = now;
  }
  for (std::size_t r = 0; r < robots; ++r) plan.robots[r].violations = trackers[r].violations();
  for (std::size_t r = 0; r < clearances.size(); ++r) {
    const auto point = [&](const ClearanceWatch::Record& record) {
      return ClearancePoint{record.time_s, record.position, record.nearest.distance,
                            record.nearest.distance - plan.params.robot.radius,
                            plan.obstacles->label(record.nearest.obstacle)};
    };
    const std::optional<ClearanceWatch::Record>& least = clearances[r].least();
    if (!least) continue;
    RobotClearance clearance{point(*least), std::nullopt};
    if (const auto& breach = clearances[r].first_breach()) clearance.breach = point(*breach);
    plan.robots[r].clearance = std::move(clearance);
  }
  plan.closest = closest.result(plan.robots);
  return any_over;
}

// A pass that lowers time-scaling limits samples as the plan will be driven (PlanSampler), since the limits
// become the plan; any other samples what it checks (PassSampler).
bool evaluate(Plan& plan, LeaderLimits* limits, const PlanProgress& progress, double& work) {
  return limits ? evaluate_with<PlanSampler>(plan, limits, progress, work)
                : evaluate_with<PassSampler>(plan, limits, progress, work);
}

// Refuses, before the pass, a plan whose closest approach would check more pairs than it can afford: those
// within 1.5 times the first sample's closest distance (ClosestTracker's list), which robots on top of each
// other make every pair of them; in a tree, at every sample, counted at kClosestPairUnits each.
void require_closest_pairs(const Plan& plan) {
  constexpr double kClosestPairUnits = 0.5;  // a candidate's distance against a robot-sample (bench_cost_model)
  PlanSampler sampler(plan);
  std::vector<Eigen::Vector2d> start;
  for (const ReferenceState& state : sampler.at(0.0)) start.emplace_back(state.x, state.y);
  const double closest = min_pair_distance(start);
  const double radius = std::isfinite(closest) && closest > 0.0 ? 1.5 * closest : 1e-3;
  const bool rigid = std::all_of(plan.robots.begin(), plan.robots.end(), rides_leader_frame);
  const double samples = rigid ? 1.0 : static_cast<double>(plan.times.size());
  const double room = std::min(plan.params.max_samples / (samples * kClosestPairUnits), kMaxClosestPairs);
  const std::size_t pairs = count_pairs_within(start, radius, static_cast<std::size_t>(room) + 1);
  if (static_cast<double>(pairs) > room) {
    throw ParameterError(
        plan.params.formation.shape == FormationShape::custom ? "formation.followers" : "formation.spacing",
        "the closest approach would check more than " + std::to_string(static_cast<std::size_t>(room)) +
            " pairs of robots within " + format_value(radius) + " m of each other at " + format_value(samples) +
            " samples each (robots on top of each other pair with all of them; "
            "limit " +
            format_value(plan.params.max_samples) + ", raise it with --max-samples; at most " +
            format_value(kMaxClosestPairs) + " pairs in any case)");
  }
}

// The limits time scaling starts from: the leader's own, at knots every 5 cm of its path.
LeaderLimits leader_limits(const Plan& plan) {
  const PlanningParams& params = plan.params;
  const double length = plan.leader.arc().length();
  constexpr double kGridStep = 0.05;  // m between speed-limit knots
  constexpr double kMaxKnots = 1e6;   // beyond 50 km the knots spread out, so that memory stays bounded
  const auto knots = static_cast<std::size_t>(std::min(kMaxKnots, std::max(200.0, std::ceil(length / kGridStep)))) + 1;
  LeaderLimits limits{std::vector<double>(knots), std::vector<double>(knots, params.leader.max_speed),
                      std::vector<double>(knots - 1, params.leader.max_accel)};
  for (std::size_t j = 0; j < knots; ++j)
    limits.grid[j] = length * static_cast<double>(j) / static_cast<double>(knots - 1);
  return limits;
}

// Leader times at which reshape: auto wants the narrow shape in place are padded by this much (s) on each side.
constexpr double kReshapeMargin = 1.0;

// Whether any follower of the leader at `places` in its frame would come closer to an obstacle than `required`.
bool clips(const ObstacleField& field, const FrameMotion& leader, const std::vector<Eigen::Vector2d>& places,
           double required) {
  return std::any_of(places.begin(), places.end(), [&](const Eigen::Vector2d& place) {
    return field.nearest(follower_position(leader.position, leader.heading, place)).distance < required;
  });
}

// reshape: auto's transitions: over every stretch of the leader's motion where the formation's own shape would
// clip an obstacle and formation.narrow would not, the narrow shape is in place (its transition ends
// kReshapeMargin before the stretch) and the formation changes back kReshapeMargin after it, unless the
// leader arrives first. Stretches closer than a return and a new transition merge.
std::vector<TransitionSpec> auto_transitions(const Plan& plan, const std::vector<Eigen::Vector2d>& own) {
  const FormationParams& formation = plan.params.formation;
  if (!plan.obstacles || own.empty()) return {};
  const std::vector<Eigen::Vector2d> narrow = shape_places(formation.narrow, own, formation.spacing, "formation.narrow");
  const double required = plan.params.robot.radius + plan.params.robot.clearance;
  const double period = formation.transition_time;
  std::vector<std::pair<double, double>> stretches;  // leader times [first, last] that need the narrow shape
  for (std::size_t k = 0; k < plan.times.size(); ++k) {
    const double t = plan.times[k];
    const FrameMotion leader = plan.leader.motion_at(t);
    if (!clips(*plan.obstacles, leader, own, required) || clips(*plan.obstacles, leader, narrow, required)) continue;
    if (!stretches.empty() && t - stretches.back().second <= 2.0 * (period + kReshapeMargin)) {
      stretches.back().second = t;
    } else {
      stretches.emplace_back(t, t);
    }
  }
  std::vector<TransitionSpec> transitions;
  const MotionProfile& profile = plan.profile();
  for (const auto& [first, last] : stretches) {
    const double start = std::max(0.0, first - period - kReshapeMargin);
    transitions.push_back({profile.at(start).s, std::nullopt, formation.narrow});
    const double back = last + kReshapeMargin;
    if (back + period <= plan.leader.duration()) {
      transitions.push_back({profile.at(back).s, std::nullopt, ShapeSpec{ShapeSpec::Kind::formation, {}}});
    }
  }
  return transitions;
}

// Each robot's offset schedule and the plan's transitions, from formation.transitions or reshape: auto: at
// each transition the leader's own followers move to the new shape's places (assign_places), checked
// against robot.min_separation exactly (closest_during_transition, the leader included). Followers of
// followers keep their offsets in their parents' frames. Throws ParameterError naming the transition.
void schedule_transitions(Plan& plan) {
  const FormationParams& formation = plan.params.formation;
  for (RobotPlan& robot : plan.robots) robot.schedule = OffsetSchedule(robot.offset);
  plan.transitions.clear();
  if (formation.transitions.empty() && formation.reshape == ReshapeMode::off) return;
  const std::vector<std::size_t> children = plan.children_of(0);
  const bool automatic = formation.reshape == ReshapeMode::automatic;
  const std::string list_key = automatic ? "formation.reshape" : "formation.transitions";
  if (children.size() > kMaxReshapeFollowers) {
    throw ParameterError(list_key, "a formation that changes shape may have at most " +
                                       std::to_string(kMaxReshapeFollowers) + " followers of the leader; it has " +
                                       std::to_string(children.size()));
  }
  std::vector<Eigen::Vector2d> own;
  for (const std::size_t c : children) own.push_back(plan.robots[c].offset);
  const std::vector<TransitionSpec> specs = automatic ? auto_transitions(plan, own) : formation.transitions;
  const MotionProfile& profile = plan.profile();
  const double length = plan.leader.arc().length();
  const double period = formation.transition_time;
  std::vector<Eigen::Vector2d> current = own;
  std::vector<std::vector<OffsetMove>> moves(children.size());
  double previous_end = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const TransitionSpec& spec = specs[i];
    const std::string key = automatic ? list_key : list_key + "[" + std::to_string(i) + "]";
    const std::string what = automatic ? "the change to " + shape_name(spec.shape) : "the transition";
    double at_s = spec.at_s.value_or(0.0);
    if (spec.at_waypoint) {
      const std::size_t waypoints = plan.params.leader.waypoints.size();
      if (*spec.at_waypoint >= waypoints) {
        throw ParameterError(key + ".at_waypoint", std::to_string(*spec.at_waypoint) + " is not a waypoint: " +
                                                       "leader.waypoints has " + std::to_string(waypoints));
      }
      at_s = plan.leader.arc().arc_length_at(static_cast<double>(*spec.at_waypoint + 1));
    }
    if (at_s > length) {
      throw ParameterError(key + ".at_s", format_value(at_s) + " m is beyond the end of the leader's path, " +
                                              format_value(length) + " m long");
    }
    const double start = profile.time_at(at_s);
    const std::string when = " at t = " + format_value(start) + " s (s = " + format_value(at_s) + " m)";
    if (start < previous_end) {
      throw ParameterError(key, what + " starts" + when + ", before the one before it ends at t = " +
                                    format_value(previous_end) + " s; each takes formation.transition_time = " +
                                    format_value(period) + " s");
    }
    if (start + period > plan.leader.duration()) {
      throw ParameterError(key, what + " starts" + when + " and would end at t = " + format_value(start + period) +
                                    " s, after the leader arrives at t = " + format_value(plan.leader.duration()) +
                                    " s; a follower's place changes only while the leader moves");
    }
    const std::vector<Eigen::Vector2d> places = shape_places(spec.shape, own, formation.spacing, key + ".shape");
    const std::vector<std::size_t> assignment = assign_places(current, places);
    std::vector<Eigen::Vector2d> from{Eigen::Vector2d::Zero()}, to{Eigen::Vector2d::Zero()};  // the leader first
    for (std::size_t k = 0; k < children.size(); ++k) {
      from.push_back(current[k]);
      to.push_back(places[assignment[k]]);
    }
    const TransitionApproach approach = closest_during_transition(from, to);
    if (approach.distance_m < plan.params.robot.min_separation) {
      const auto name = [&](std::size_t j) { return j == 0 ? std::string(kLeaderName) : plan.robots[children[j - 1]].name; };
      throw ParameterError(key, name(approach.i) + " and " + name(approach.j) + " would come within " +
                                    format_value(approach.distance_m) + " m of each other during " + what + when +
                                    ", closer than robot.min_separation " +
                                    format_value(plan.params.robot.min_separation) + " m");
    }
    for (std::size_t k = 0; k < children.size(); ++k) {
      if (to[k + 1] != current[k]) moves[k].push_back({start, period, current[k], to[k + 1]});
      current[k] = to[k + 1];
    }
    plan.transitions.push_back({start, start + period, at_s, shape_name(spec.shape)});
    previous_end = start + period;
  }
  for (std::size_t k = 0; k < children.size(); ++k) {
    plan.robots[children[k]].schedule = OffsetSchedule(own[k], std::move(moves[k]));
  }
}

// Lowers the leader's speed and acceleration limits over s where the robots need them (lower_limits_at)
// and re-plans, until every wheel is within its limits or the iterations run out (a reversing follower
// cannot be fixed by speed). `limits` and `over` come from the pass over the plan as it is.
void scale_time(Plan& plan, LeaderLimits& limits, bool over, const PlanProgress& progress, double& work) {
  const PlanningParams& params = plan.params;
  constexpr int kMaxIterations = 12;
  plan.time_scaling.original_duration_s = plan.leader.duration();
  for (int iteration = 1; iteration <= kMaxIterations && over; ++iteration) {
    plan.time_scaling.applied = true;
    plan.time_scaling.iterations = iteration;
    MotionProfile scaled = MotionProfile::time_scaled(limits.grid, limits.speed, params.leader.max_accel, limits.accel);
    require_pass_budget(
        params, scaled.duration(), plan.followers, true, work, "leader.time_scaling",
        "slowing the leader to " + format_value(scaled.duration()) + " s so that every wheel fits its limits");
    plan.leader = LeaderTrajectory(plan.leader.arc(), std::move(scaled), params.robot.wheel_base);
    plan.times = TimeGrid(plan.leader.duration(), params.dt);
    schedule_transitions(plan);  // a transition starts at its arc length, now reached at another time
    over = evaluate(plan, &limits, progress, work);
  }
}

// The plan's robots: the leader, then each follower with the index of the robot it follows.
std::vector<RobotPlan> robot_plans(const std::vector<FollowerSpec>& followers) {
  std::vector<RobotPlan> robots;
  robots.reserve(followers.size() + 1);
  robots.push_back({std::string(kLeaderName), Eigen::Vector2d::Zero(), "", std::nullopt, 0.0, 0.0, {}, {}, {}});
  std::unordered_map<std::string, std::size_t> index_of{{std::string(kLeaderName), 0}};
  for (const FollowerSpec& spec : followers) {
    // formation_followers orders each follower after its parent.
    robots.push_back({spec.name, spec.offset, spec.parent, index_of.at(spec.parent), 0.0, 0.0, {}, {}, spec.offset});
    index_of.emplace(spec.name, robots.size() - 1);
  }
  return robots;
}

}  // namespace

Separation closest_approach(const Plan& plan) {
  ClosestTracker closest(plan.robots);
  PlanSampler sampler(plan);
  for (std::size_t k = 0; k < plan.times.size(); ++k) closest.add(sampler.at(plan.times[k]));
  return closest.result(plan.robots);
}

Plan make_plan(const PlanningParams& params, const PlanProgress& progress) {
  params.validate();
  ArcLengthTable arc(leader_path(params));
  // A goal a denormal away along x still passes the cubic's domain check, with a path of no length.
  constexpr double kMinPathLength = 1e-3;  // m
  if (!(arc.length() >= kMinPathLength)) {
    throw ParameterError("leader.goal.x", "the path from the start to the goal is " + format_value(arc.length()) +
                                              " m long; it must be at least " + format_value(kMinPathLength) + " m");
  }
  MotionProfile profile = MotionProfile::trapezoidal(arc.length(), params.leader.max_speed, params.leader.max_accel);
  std::vector<FollowerSpec> followers = formation_followers(params.formation);
  const bool scaling = params.leader.time_scaling == TimeScaling::automatic;
  require_pass_budget(params, profile.duration(), followers, scaling, 0.0, "dt", "sampling the plan");
  Plan plan{params, LeaderTrajectory(std::move(arc), std::move(profile), params.robot.wheel_base), {}, {}, {}, {}, {},
            {}, {}};
  if (!params.obstacles.empty()) {
    plan.obstacles = std::make_shared<const ObstacleField>(params.obstacles.obstacles, params.obstacles.arena());
  }
  plan.times = TimeGrid(plan.leader.duration(), params.dt);
  plan.robots = robot_plans(followers);
  plan.followers = std::move(followers);
  schedule_transitions(plan);
  require_closest_pairs(plan);
  LeaderLimits limits = scaling ? leader_limits(plan) : LeaderLimits{};
  double work = 0.0;
  const bool over = evaluate(plan, scaling ? &limits : nullptr, progress, work);
  const bool violated =
      std::any_of(plan.robots.begin(), plan.robots.end(), [](const RobotPlan& robot) { return !robot.feasible(); });
  if (scaling && violated) scale_time(plan, limits, over, progress, work);
  if (progress) progress(1.0, work);
  return plan;
}

void require_drivable(const Plan& plan, bool allow_infeasible) {
  if (allow_infeasible) return;
  const std::vector<std::string> reasons = plan.refusals();
  if (reasons.empty()) return;
  std::string message = "the plan is refused:";
  for (const std::string& reason : reasons) message += "\n  " + reason;
  // Slowing down helps a wheel, not a robot on its way into an obstacle.
  const bool wheels =
      std::any_of(plan.robots.begin(), plan.robots.end(), [](const RobotPlan& r) { return !r.feasible(); });
  const bool only_obstacles =
      !wheels && reasons.size() == static_cast<std::size_t>(std::count_if(
                                       plan.robots.begin(), plan.robots.end(),
                                       [](const RobotPlan& r) { return r.clearance && r.clearance->breach; }));
  message += only_obstacles
                 ? "\n(move the path's waypoints or the obstacles, or pass --allow-infeasible)"
                 : "\n(set leader.time_scaling: auto to slow the leader where needed, or pass --allow-infeasible)";
  throw std::runtime_error(message);
}

}  // namespace formation
