#include "formation/planning/plan.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <stdexcept>
#include <utility>

#include "formation/core/validation.hpp"

namespace formation {

std::string to_string(ViolationKind kind) {
  switch (kind) {
    case ViolationKind::wheel_speed: return "wheel_speed";
    case ViolationKind::reverse: return "reverse";
    case ViolationKind::wheel_accel: return "wheel_accel";
  }
  return "unknown";
}

std::string Violation::describe(const std::string& robot) const {
  const std::string from = " from t = " + format_value(first_time_s) + " s (worst " + format_value(worst_value);
  switch (kind) {
    case ViolationKind::reverse:
      return robot + ": would have to reverse (v = " + format_value(first_value) + " m/s)" + from + " m/s at t = " +
             format_value(worst_time_s) + " s); a follower beyond the leader's turning centre cannot keep its place";
    case ViolationKind::wheel_accel:
      return robot + ": wheel acceleration " + format_value(first_value) + " m/s^2 exceeds robot.max_wheel_accel " +
             format_value(limit) + " m/s^2" + from + " m/s^2 at t = " + format_value(worst_time_s) + " s)";
    case ViolationKind::wheel_speed: break;
  }
  return robot + ": wheel speed " + format_value(first_value) + " m/s exceeds robot.max_wheel_speed " +
         format_value(limit) + " m/s" + from + " m/s at t = " + format_value(worst_time_s) + " s)";
}

std::vector<std::string> Plan::refusals() const {
  std::vector<std::string> reasons;
  for (const RobotPlan& robot : robots) {
    for (const Violation& violation : robot.violations) reasons.push_back(violation.describe(robot.name));
  }
  if (robots.size() > 1 && closest.distance_m < params.robot.min_separation) {
    reasons.push_back(closest.a + " and " + closest.b + " come within " + format_value(closest.distance_m) +
                      " m of each other at t = " + format_value(closest.time_s) + " s, closer than robot.min_separation " +
                      format_value(params.robot.min_separation) + " m");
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
  return index_of(robots[robot].parent);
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

ReferenceState follower_reference(double t, const FrameMotion& leader, const Eigen::Vector2d& offset,
                                  double wheel_base) {
  return reference_from_motion(t, attached_point_motion(leader, offset), leader.heading, leader.omega, wheel_base);
}

std::vector<Violation> find_violations(const std::vector<ReferenceState>& states, const RobotParams& robot) {
  // A hair of tolerance so that a wheel exactly at its limit (a plan scaled to it) is not reported.
  constexpr double kTolerance = 1e-9;
  std::map<ViolationKind, Violation> found;
  const auto record = [&](ViolationKind kind, double t, double value, double limit, bool worse) {
    auto [it, inserted] = found.try_emplace(kind, Violation{kind, t, value, t, value, limit});
    if (!inserted && worse) {
      it->second.worst_time_s = t;
      it->second.worst_value = value;
    }
  };
  const std::vector<WheelSpeeds> accelerations = wheel_accelerations(states);
  for (std::size_t k = 0; k < states.size(); ++k) {
    const ReferenceState& state = states[k];
    const double accel = std::max(std::abs(accelerations[k].left), std::abs(accelerations[k].right));
    if (accel > robot.max_wheel_accel + kTolerance) {
      const auto existing = found.find(ViolationKind::wheel_accel);
      record(ViolationKind::wheel_accel, state.t, accel, robot.max_wheel_accel,
             existing != found.end() && accel > existing->second.worst_value);
    }
    const double wheel = std::max(std::abs(state.v_left), std::abs(state.v_right));
    if (wheel > robot.max_wheel_speed + kTolerance) {
      const auto existing = found.find(ViolationKind::wheel_speed);
      record(ViolationKind::wheel_speed, state.t, wheel, robot.max_wheel_speed,
             existing != found.end() && wheel > existing->second.worst_value);
    }
    if (state.v < -kTolerance) {
      const auto existing = found.find(ViolationKind::reverse);
      record(ViolationKind::reverse, state.t, state.v, 0.0, existing != found.end() && state.v < existing->second.worst_value);
    }
  }
  std::vector<Violation> violations;
  for (auto& [kind, violation] : found) violations.push_back(violation);
  return violations;
}

std::vector<WheelSpeeds> wheel_accelerations(const std::vector<ReferenceState>& states) {
  std::vector<WheelSpeeds> accelerations(states.size());
  for (std::size_t k = 1; k < states.size(); ++k) {
    const double dt = states[k].t - states[k - 1].t;
    if (dt <= 0.0) continue;
    accelerations[k] = {(states[k].v_left - states[k - 1].v_left) / dt, (states[k].v_right - states[k - 1].v_right) / dt};
  }
  return accelerations;
}

Separation closest_approach(const std::vector<RobotPlan>& robots) {
  Separation closest{"", "", 0.0, std::numeric_limits<double>::infinity()};
  for (std::size_t a = 0; a < robots.size(); ++a) {
    for (std::size_t b = a + 1; b < robots.size(); ++b) {
      const auto& sa = robots[a].states;
      const auto& sb = robots[b].states;
      for (std::size_t k = 0; k < std::min(sa.size(), sb.size()); ++k) {
        const double d = std::hypot(sa[k].x - sb[k].x, sa[k].y - sb[k].y);
        if (d < closest.distance_m) closest = {robots[a].name, robots[b].name, sa[k].t, d};
      }
    }
  }
  return closest;
}

namespace {

Path make_path(const LeaderParams& leader) {
  if (leader.path == PathKind::cubic) return make_cubic_path(leader.start, leader.goal);
  return make_route(leader.path, leader.start, leader.waypoints, leader.goal);
}

// Each robot's frame along the leader's arc length s (rates per metre of s, see at_speed), for followers
// that follow another follower (a tree): their frame turns with their own heading, whose second
// derivative is a central difference of the exact first. Along s rather than in time, nothing divides by
// a speed that vanishes when the formation stands still.
class FrameEvaluator {
 public:
  FrameEvaluator(const LeaderTrajectory& leader, const std::vector<FollowerSpec>& followers, double wheel_base)
      : leader_(leader), followers_(followers), wheel_base_(wheel_base) {
    std::map<std::string, std::size_t> robot_of{{std::string(kLeaderName), 0}};
    for (std::size_t i = 0; i < followers.size(); ++i) robot_of[followers[i].name] = i + 1;
    for (const FollowerSpec& follower : followers) parent_.push_back(robot_of.at(follower.parent));
  }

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

 private:
  // The leader's s, v and a at time t; after the plan's end it holds still at the goal.
  [[nodiscard]] ProfileSample leader_at(double t) const {
    const ProfileSample sample = leader_.profile().at(t);
    return t <= leader_.duration() ? sample : ProfileSample{sample.s, 0.0, 0.0};
  }

  [[nodiscard]] ReferenceState reference_along(std::size_t i, double s, double v, double a, double t) const {
    const FrameMotion parent = frame(parent_[i], s);
    return reference_from_geometry(t, attached_point_motion(parent, followers_[i].offset), parent.heading,
                                   parent.omega, v, a, wheel_base_);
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
    FrameMotion geometry = attached_point_motion(frame(parent_[i], s), followers_[i].offset);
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

  const LeaderTrajectory& leader_;
  const std::vector<FollowerSpec>& followers_;
  double wheel_base_;
  std::vector<std::size_t> parent_;  // the robot each follower follows
  mutable std::map<std::pair<std::size_t, double>, FrameMotion> frames_;
};

}  // namespace

ReferenceState reference_at(const Plan& plan, std::size_t robot, double t) {
  const double clamped = std::clamp(t, 0.0, plan.leader.duration());
  ReferenceState state = robot == 0 ? plan.leader.state_at(clamped)
                                    : FrameEvaluator(plan.leader, plan.followers, plan.params.robot.wheel_base)
                                          .reference(robot - 1, clamped);
  state.t = t;
  if (t > plan.leader.duration()) state.accel = 0.0;  // holding at the goal
  return state;
}

FrameMotion frame_motion_at(const Plan& plan, std::size_t robot, double t) {
  return FrameEvaluator(plan.leader, plan.followers, plan.params.robot.wheel_base).motion(robot, std::max(0.0, t));
}

namespace {

// Samples every robot's reference on the plan's time grid, with the paper's velocities and the limits
// each breaks.
void sample_robots(Plan& plan) {
  const PlanningParams& params = plan.params;
  const double wheel_base = params.robot.wheel_base;
  plan.times = sample_times(plan.leader.duration(), params.dt);
  plan.robots.clear();
  RobotPlan leader{std::string(kLeaderName), Eigen::Vector2d::Zero(), "", {}, {}, 0.0, 0.0, {}};
  leader.states.reserve(plan.times.size());
  for (const double t : plan.times) {
    leader.states.push_back(plan.leader.state_at(t));
    leader.paper.push_back(plan.leader.paper_at(t));
  }
  plan.robots.push_back(std::move(leader));

  for (const FollowerSpec& spec : plan.followers) {
    plan.robots.push_back({spec.name, spec.offset, spec.parent, {}, {}, 0.0, 0.0, {}});
    plan.robots.back().states.reserve(plan.times.size());
  }
  // Time by time, so that the frames shared at one time are forgotten before the next.
  FrameEvaluator frames(plan.leader, plan.followers, wheel_base);
  for (const double t : plan.times) {
    for (std::size_t i = 0; i < plan.followers.size(); ++i) plan.robots[i + 1].states.push_back(frames.reference(i, t));
    frames.forget();
  }
  for (std::size_t i = 0; i < plan.followers.size(); ++i) {
    RobotPlan& robot = plan.robots[i + 1];
    std::vector<Eigen::Vector2d> positions;
    positions.reserve(robot.states.size());
    for (const ReferenceState& state : robot.states) positions.emplace_back(state.x, state.y);
    robot.paper = paper_follower_velocities(positions, plan.times, wheel_base);
  }
  for (RobotPlan& robot : plan.robots) {
    for (const ReferenceState& state : robot.states) {
      robot.max_speed = std::max(robot.max_speed, std::abs(state.v));
      robot.max_wheel_speed = std::max({robot.max_wheel_speed, std::abs(state.v_left), std::abs(state.v_right)});
    }
    robot.violations = find_violations(robot.states, params.robot);
  }
}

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

WheelLoad wheel_load(const Plan& plan, const std::vector<std::vector<WheelSpeeds>>& accelerations, std::size_t k) {
  const RobotParams& limits = plan.params.robot;
  const ReferenceState& leader = plan.robots[0].states[k];
  const double dt = k > 0 ? plan.times[k] - plan.times[k - 1] : 0.0;
  // The leader's acceleration as the wheels' finite differences see it.
  const double leader_accel = dt > 0.0 ? (leader.v - plan.robots[0].states[k - 1].v) / dt : 0.0;
  WheelLoad load;
  for (std::size_t r = 0; r < plan.robots.size(); ++r) {
    const ReferenceState& state = plan.robots[r].states[k];
    for (const auto& [speed, accel] : {std::pair{state.v_left, accelerations[r][k].left}, std::pair{state.v_right, accelerations[r][k].right}}) {
      load.speed_ratio = std::max(load.speed_ratio, std::abs(speed) / limits.max_wheel_speed);
      load.accel_ratio = std::max(load.accel_ratio, std::abs(accel) / limits.max_wheel_accel);
      const double g = speed / leader.v;
      load.gain = std::max(load.gain, std::abs(g));
      load.curve = std::max(load.curve, std::abs(accel - leader_accel * g) / (leader.v * leader.v));
    }
  }
  return load;
}

// Refuses, before any sampling, a plan whose samples of every robot would exceed params.max_samples; `key`
// is what the user would change.
void require_budget(const PlanningParams& params, double duration, std::size_t robots, const std::string& key,
                    const std::string& why) {
  const double samples = (std::floor(duration / params.dt) + 2.0) * static_cast<double>(robots);
  if (!(samples <= params.max_samples)) {
    throw ParameterError(key, why + " would need " + format_value(samples) + " samples (" + std::to_string(robots) +
                                  " robots × " + format_value(duration) + " s / " + format_value(params.dt) +
                                  " s; limit " + format_value(params.max_samples) + ", raise it with --max-samples)");
  }
}

// The leader's speed limit at knots in s and acceleration limit over the cells between them.
struct LeaderLimits {
  std::vector<double> grid;   ///< m, the knots
  std::vector<double> speed;  ///< m/s at each knot
  std::vector<double> accel;  ///< m/s² over each cell
};

constexpr double kScalingMargin = 0.97;  // aim a little below each limit so that the re-plan lands inside it

// Lowers `limits` over the knots that sample k of `plan` spans, where its wheels need it, given the limits
// the plan was made with (`planned`). Returns whether the sample overloads a wheel. At the sample the
// acceleration is capped at (max_wheel_accel − v²·H)/G, so that the budget the curve leaves is not
// exceeded wherever the leader speeds up or slows down; where the curve alone takes most of the budget,
// the speed is lowered until it takes half.
bool lower_limits_at(const Plan& plan, const std::vector<std::vector<WheelSpeeds>>& accelerations, std::size_t k,
                     double cell_start, const LeaderLimits& planned, LeaderLimits& limits) {
  const double length = plan.leader.arc().length();
  const std::size_t knots = limits.grid.size();
  const double budget = kScalingMargin * plan.params.robot.max_wheel_accel;
  const double s = plan.profile().at(plan.times[k]).s;
  const double leader_v = plan.robots[0].states[k].v;
  const WheelLoad load = wheel_load(plan, accelerations, k);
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

// Lowers the leader's speed and acceleration limits over s where the robots need them (lower_limits_at)
// and re-plans, until every wheel is within its limits or the iterations run out (a reversing follower
// cannot be fixed by speed).
void scale_time(Plan& plan) {
  const PlanningParams& params = plan.params;
  const double length = plan.leader.arc().length();
  constexpr double kGridStep = 0.05;      // m between speed-limit knots
  constexpr double kMaxKnots = 1e6;       // beyond 50 km the knots spread out, so that memory stays bounded
  constexpr int kMaxIterations = 12;
  const auto knots = static_cast<std::size_t>(std::min(kMaxKnots, std::max(200.0, std::ceil(length / kGridStep)))) + 1;
  LeaderLimits limits{std::vector<double>(knots), std::vector<double>(knots, params.leader.max_speed),
                      std::vector<double>(knots - 1, params.leader.max_accel)};
  for (std::size_t j = 0; j < knots; ++j) limits.grid[j] = length * static_cast<double>(j) / static_cast<double>(knots - 1);
  plan.time_scaling.original_duration_s = plan.leader.duration();
  for (int iteration = 1; iteration <= kMaxIterations; ++iteration) {
    std::vector<std::vector<WheelSpeeds>> accelerations;
    for (const RobotPlan& robot : plan.robots) accelerations.push_back(wheel_accelerations(robot.states));
    // The limits this plan was made with: a breach despite them needs more than them.
    const LeaderLimits planned = limits;
    bool any_over = false;
    double previous_s = 0.0;
    for (std::size_t k = 1; k < plan.times.size(); ++k) {
      const double cell_start = previous_s;
      previous_s = plan.profile().at(plan.times[k]).s;
      if (plan.robots[0].states[k].v < 1e-6) continue;
      any_over = lower_limits_at(plan, accelerations, k, cell_start, planned, limits) || any_over;
    }
    if (!any_over) break;
    plan.time_scaling.applied = true;
    plan.time_scaling.iterations = iteration;
    MotionProfile scaled = MotionProfile::time_scaled(limits.grid, limits.speed, params.leader.max_accel, limits.accel);
    require_budget(params, scaled.duration(), plan.robots.size(), "leader.time_scaling",
                   "slowing the leader to " + format_value(scaled.duration()) + " s so that every wheel fits its limits");
    plan.leader = LeaderTrajectory(plan.leader.arc(), std::move(scaled), params.robot.wheel_base);
    sample_robots(plan);
  }
}

}  // namespace

Plan make_plan(const PlanningParams& params) {
  params.validate();
  ArcLengthTable arc(make_path(params.leader));
  // A goal a denormal away along x still passes the cubic's domain check, with a path of no length.
  constexpr double kMinPathLength = 1e-3;  // m
  if (!(arc.length() >= kMinPathLength)) {
    throw ParameterError("leader.goal.x", "the path from the start to the goal is " + format_value(arc.length()) +
                                            " m long; it must be at least " + format_value(kMinPathLength) + " m");
  }
  MotionProfile profile = MotionProfile::trapezoidal(arc.length(), params.leader.max_speed, params.leader.max_accel);
  std::vector<FollowerSpec> followers = formation_followers(params.formation);
  require_budget(params, profile.duration(), followers.size() + 1, "dt", "sampling the plan");
  Plan plan{params, LeaderTrajectory(std::move(arc), std::move(profile), params.robot.wheel_base), {}, {}, {}, {}, {}};
  plan.followers = std::move(followers);
  sample_robots(plan);
  const bool violated = std::any_of(plan.robots.begin(), plan.robots.end(),
                                    [](const RobotPlan& robot) { return !robot.feasible(); });
  if (params.leader.time_scaling == TimeScaling::automatic && violated) scale_time(plan);
  plan.closest = closest_approach(plan.robots);
  return plan;
}

void require_drivable(const Plan& plan, bool allow_infeasible) {
  if (allow_infeasible) return;
  const std::vector<std::string> reasons = plan.refusals();
  if (reasons.empty()) return;
  std::string message = "the plan is refused:";
  for (const std::string& reason : reasons) message += "\n  " + reason;
  message += "\n(set leader.time_scaling: auto to slow the leader where needed, or pass --allow-infeasible)";
  throw std::runtime_error(message);
}

}  // namespace formation
