#include "formation/planning/plan.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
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
  WheelSpeeds acceleration;
  if (previous_ && state.t - previous_->t > 0.0) {
    const double dt = state.t - previous_->t;
    acceleration = {(state.v_left - previous_->v_left) / dt, (state.v_right - previous_->v_right) / dt};
  }
  const double accel = std::max(std::abs(acceleration.left), std::abs(acceleration.right));
  if (accel > limits_.max_wheel_accel + kTolerance) {
    record(ViolationKind::wheel_accel, accel, limits_.max_wheel_accel, [&](double worst) { return accel > worst; });
  }
  const double wheel = std::max(std::abs(state.v_left), std::abs(state.v_right));
  if (wheel > limits_.max_wheel_speed + kTolerance) {
    record(ViolationKind::wheel_speed, wheel, limits_.max_wheel_speed, [&](double worst) { return wheel > worst; });
  }
  if (state.v < -kTolerance) {
    record(ViolationKind::reverse, state.v, 0.0, [&](double worst) { return state.v < worst; });
  }
  previous_ = state;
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

// Each robot's frame along the leader's arc length s (rates per metre of s, see at_speed), for followers
// that follow another follower (a tree): their frame turns with their own heading, whose second
// derivative is a central difference of the exact first. Along s rather than in time, nothing divides by
// a speed that vanishes when the formation stands still.
class FrameEvaluator {
 public:
  FrameEvaluator(const LeaderTrajectory& leader, const std::vector<RobotPlan>& robots, double wheel_base)
      : leader_(leader), robots_(robots), wheel_base_(wheel_base) {}

  /// Follower i's reference at time t (after the plan's end, at rest at its final pose).
  [[nodiscard]] ReferenceState reference(std::size_t i, double t) const {
    const ProfileSample leader = leader_at(t);
    return reference_along(i, leader.s, leader.v, leader.a, t);
  }

  /// The motion in time of robot `robot`'s frame (0 the leader, i + 1 follower i) at time t.
  [[nodiscard]] FrameMotion motion(std::size_t robot, double t) const {
    const ProfileSample leader = leader_at(t);
    return at_speed(frame(robot, leader.s), leader.v, leader.a);
  }

  /// Drops the frames computed so far.
  void forget() { frames_.clear(); }

  /// How many frames it has computed (each once per arc length): the work tree_frames_per_sample counts.
  [[nodiscard]] std::size_t frames() const noexcept { return frames_.size(); }

 private:
  // The leader's s, v and a at time t; after the plan's end it holds still at the goal.
  [[nodiscard]] ProfileSample leader_at(double t) const {
    const ProfileSample sample = leader_.profile().at(t);
    return t <= leader_.duration() ? sample : ProfileSample{sample.s, 0.0, 0.0};
  }

  [[nodiscard]] ReferenceState reference_along(std::size_t i, double s, double v, double a, double t) const {
    const FrameMotion parent = frame(parent_index(i), s);
    return reference_from_geometry(t, attach(parent, i, s), parent.heading, parent.omega, v, a, wheel_base_);
  }

  // Follower i's point in its parent's frame at arc length s, its offset moving when the formation reshapes.
  [[nodiscard]] FrameMotion attach(const FrameMotion& parent, std::size_t i, double s) const {
    const RobotPlan& robot = robots_[i + 1];
    if (robot.schedule.constant()) return attached_point_motion(parent, robot.offset);
    return attached_point_motion(parent, offset_at_arc(leader_.profile(), robot.schedule, s),
                                 heading_vector(parent.heading));
  }

  // Every follower of a robot asks for its frame at the same s, and a tree's numerical θ'' asks again at
  // s ± h: each frame is computed once per arc length.
  [[nodiscard]] FrameMotion frame(std::size_t robot, double s) const {
    const auto key = std::pair{robot, s};
    if (const auto found = frames_.find(key); found != frames_.end()) return found->second;
    const FrameMotion geometry = robot == 0 ? leader_.geometry_at(s) : follower_frame(robot - 1, s);
    frames_.emplace(key, geometry);
    return geometry;
  }

  [[nodiscard]] FrameMotion follower_frame(std::size_t i, double s) const {
    FrameMotion geometry = attach(frame(parent_index(i), s), i, s);
    // At unit speed along s, the reference's heading and ω are the frame's heading and θ'.
    const ReferenceState unit = reference_along(i, s, 1.0, 0.0, 0.0);
    geometry.heading = unit.heading;
    geometry.omega = unit.omega;
    geometry.alpha = turn_rate(i, s);
    return geometry;
  }

  // θ'' by a central difference of the exact θ'. Near the path's ends the stencil reaches past them,
  // where the leader's geometry continues its end segments: a one-sided stencil would leave a jump where
  // the stencils meet, and each robot further down the tree would differentiate that jump again.
  [[nodiscard]] double turn_rate(std::size_t i, double s) const {
    const double h = 1e-3;  // m: balances the difference's truncation (h²) against rounding (ε/h)
    return (turn(i, s + h) - turn(i, s - h)) / (2.0 * h);
  }

  [[nodiscard]] double turn(std::size_t i, double s) const { return reference_along(i, s, 1.0, 0.0, 0.0).omega; }

  // The robot follower i follows; a plan's followers all have one.
  [[nodiscard]] std::size_t parent_index(std::size_t i) const { return robots_[i + 1].parent_index.value_or(0); }

  const LeaderTrajectory& leader_;
  const std::vector<RobotPlan>& robots_;
  double wheel_base_;
  mutable std::map<std::pair<std::size_t, double>, FrameMotion> frames_;
};

}  // namespace

ObstacleDistance obstacle_distance_at(const Plan& plan, std::size_t robot, double t) {
  if (!plan.obstacles) return {std::numeric_limits<double>::infinity(), ObstacleDistance::kNone};
  const ReferenceState state = reference_at(plan, robot, t);
  return plan.obstacles->nearest({state.x, state.y});
}

ReferenceState reference_at(const Plan& plan, std::size_t robot, double t) {
  const double clamped = std::clamp(t, 0.0, plan.leader.duration());
  ReferenceState state =
      robot == 0 ? plan.leader.state_at(clamped)
                 : FrameEvaluator(plan.leader, plan.robots, plan.params.robot.wheel_base).reference(robot - 1, clamped);
  state.t = t;
  if (t > plan.leader.duration()) state.accel = 0.0;  // holding at the goal
  return state;
}

FrameMotion frame_motion_at(const Plan& plan, std::size_t robot, double t) {
  return FrameEvaluator(plan.leader, plan.robots, plan.params.robot.wheel_base).motion(robot, std::max(0.0, t));
}

PlanSampler::PlanSampler(const Plan& plan) : plan_(plan), cursor_(plan.leader.arc()), references_(plan.robots.size()) {}

const std::vector<ReferenceState>& PlanSampler::at(double t) {
  const double duration = plan_.leader.duration();
  const double clamped = std::clamp(t, 0.0, duration);
  const LeaderSample sample = plan_.leader.sample_at(clamped, cursor_);
  references_[0] = sample.state;
  if (references_.size() > 1) {
    // The leader's frame once for all its followers; a tree's deeper robots share theirs in the evaluator.
    const FrameMotion& leader = sample.geometry;
    const Eigen::Vector2d& heading = leader.velocity;  // (cos, sin) of its heading: the unit tangent
    const double wheel_base = plan_.params.robot.wheel_base;
    std::optional<FrameEvaluator> tree;
    for (std::size_t r = 1; r < references_.size(); ++r) {
      const RobotPlan& robot = plan_.robots[r];
      if (robot.parent_index.value_or(0) == 0) {
        const FrameMotion point =
            robot.schedule.constant()
                ? attached_point_motion(leader, robot.offset, heading)
                : attached_point_motion(leader, offset_at_arc(plan_.profile(), robot.schedule, sample.profile.s),
                                        heading);
        references_[r] = reference_from_geometry(clamped, point, leader.heading, heading, leader.omega,
                                                 sample.profile.v, sample.profile.a, wheel_base);
      } else {
        if (!tree) tree.emplace(plan_.leader, plan_.robots, wheel_base);
        references_[r] = tree->reference(r - 1, clamped);
      }
    }
    if (tree) frames_ += tree->frames();
  }
  for (ReferenceState& reference : references_) {
    reference.t = t;
    if (t > duration) reference.accel = 0.0;  // holding at the goal
  }
  return references_;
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
// (a tree's inner followers and theirs) are looked at.
class ClosestTracker {
 public:
  explicit ClosestTracker(const std::vector<RobotPlan>& robots) : positions_(robots.size()), rigid_(robots.size()) {
    for (std::size_t r = 0; r < robots.size(); ++r) rigid_[r] = rides_leader_frame(robots[r]);
    all_rigid_ = std::all_of(rigid_.begin(), rigid_.end(), [](bool rigid) { return rigid; });
  }

  void add(const std::vector<ReferenceState>& references) {
    if (references.size() < 2) return;
    const bool first = !neighbors_;
    if (!first && all_rigid_) return;
    for (std::size_t r = 0; r < references.size(); ++r) positions_[r] = {references[r].x, references[r].y};
    if (first) {
      // The first sample's closest distance sizes the neighbour list: later ones can only be closer to count.
      radius_ = min_pair_distance(positions_);
      neighbors_.emplace(std::isfinite(radius_) && radius_ > 0.0 ? 0.5 * radius_ : kMinMargin);
    }
    neighbors_->within(positions_, best_ ? best_->distance : radius_, pairs_);
    for (const PointPair& pair : pairs_) {
      if (!first && rigid_[pair.a] && rigid_[pair.b]) continue;
      if (!best_ || pair.distance < best_->distance ||
          (pair.distance == best_->distance && std::pair{pair.a, pair.b} < std::pair{best_->a, best_->b})) {
        best_ = pair;
        time_ = references[0].t;
      }
    }
  }

  [[nodiscard]] Separation result(const std::vector<RobotPlan>& robots) const {
    if (!best_) return {"", "", 0.0, std::numeric_limits<double>::infinity()};
    return {robots[best_->a].name, robots[best_->b].name, time_, best_->distance};
  }

 private:
  static constexpr double kMinMargin = 1e-3;  // m, for robots that start on top of each other
  std::vector<Eigen::Vector2d> positions_;
  std::vector<bool> rigid_;
  bool all_rigid_{false};
  std::optional<NeighborPairs> neighbors_;
  std::vector<PointPair> pairs_;
  double radius_{0.0};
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
bool evaluate(Plan& plan, LeaderLimits* limits, const PlanProgress& progress, double& work) {
  const std::size_t robots = plan.robots.size();
  std::vector<ViolationTracker> trackers(robots, ViolationTracker(plan.params.robot));
  for (RobotPlan& robot : plan.robots) robot.max_speed = robot.max_wheel_speed = 0.0;
  ClosestTracker closest(plan.robots);
  std::vector<ClearanceWatch> clearances;
  if (plan.obstacles) {
    clearances.assign(robots, ClearanceWatch(plan.params.robot.radius + plan.params.robot.clearance));
  }
  PlanSampler sampler(plan);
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
    const std::vector<ReferenceState>& now = sampler.at(plan.times[k]);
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
    before = now;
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
