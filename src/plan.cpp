#include "formation/plan.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>

#include "formation/validation.hpp"

namespace formation {

std::string to_string(ViolationKind kind) {
  switch (kind) {
    case ViolationKind::wheel_speed: return "wheel_speed";
    case ViolationKind::reverse: return "reverse";
  }
  return "unknown";
}

std::string Violation::describe(const std::string& robot) const {
  const std::string what = kind == ViolationKind::reverse ? "would have to reverse (v = " : "wheel speed ";
  const std::string limit_text = kind == ViolationKind::reverse ? ") against a limit of v >= " : " m/s exceeds robot.max_wheel_speed ";
  return robot + ": " + what + format_value(first_value) + limit_text + format_value(limit) + " m/s from t = " +
         format_value(first_time_s) + " s (worst " + format_value(worst_value) + " m/s at t = " +
         format_value(worst_time_s) + " s)";
}

bool Plan::feasible() const {
  return std::all_of(robots.begin(), robots.end(), [](const RobotPlan& robot) { return robot.feasible(); });
}

std::size_t Plan::index_of(const std::string& name) const {
  const auto found = std::find_if(robots.begin(), robots.end(), [&](const RobotPlan& r) { return r.name == name; });
  return static_cast<std::size_t>(found - robots.begin());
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
  for (const ReferenceState& state : states) {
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

namespace {

Path make_path(const LeaderParams& leader) {
  switch (leader.path) {
    case PathKind::cubic: return make_cubic_path(leader.start, leader.goal);
    case PathKind::hermite:
    case PathKind::quintic: break;
  }
  throw ParameterError("leader.path", "\"" + to_string(leader.path) + "\" is not available yet; use cubic");
}

// The motion of each robot's frame at time t, for followers that follow another follower (a tree):
// their frame turns with their own heading, whose rate α is a central difference of their exact ω.
class FrameEvaluator {
 public:
  FrameEvaluator(const LeaderTrajectory& leader, const std::vector<FollowerSpec>& followers, double wheel_base)
      : leader_(leader), followers_(followers), wheel_base_(wheel_base) {
    for (std::size_t i = 0; i < followers.size(); ++i) index_[followers[i].name] = i;
  }

  [[nodiscard]] FrameMotion frame(const std::string& name, double t) const {
    if (name == "leader") return leader_.motion_at(t);
    const std::size_t i = index_.at(name);
    const FrameMotion parent = frame(followers_[i].leader, t);
    FrameMotion motion = attached_point_motion(parent, followers_[i].offset);
    const ReferenceState state = reference_from_motion(t, motion, parent.heading, parent.omega, wheel_base_);
    motion.heading = state.heading;
    motion.omega = state.omega;
    const double h = 1e-4;
    const double t0 = std::max(0.0, t - h);
    const double t1 = std::min(leader_.duration(), t + h);
    motion.alpha = t1 > t0 ? (omega(i, t1) - omega(i, t0)) / (t1 - t0) : 0.0;
    return motion;
  }

  [[nodiscard]] ReferenceState reference(std::size_t i, double t) const {
    const FrameMotion parent = frame(followers_[i].leader, t);
    return follower_reference(t, parent, followers_[i].offset, wheel_base_);
  }

 private:
  [[nodiscard]] double omega(std::size_t i, double t) const { return reference(i, t).omega; }

  const LeaderTrajectory& leader_;
  const std::vector<FollowerSpec>& followers_;
  double wheel_base_;
  std::map<std::string, std::size_t> index_;
};

}  // namespace

ReferenceState reference_at(const Plan& plan, std::size_t robot, double t) {
  const double clamped = std::clamp(t, 0.0, plan.leader.duration());
  ReferenceState state = robot == 0 ? plan.leader.state_at(clamped)
                                    : FrameEvaluator(plan.leader, plan.followers, plan.scenario.robot.wheel_base)
                                          .reference(robot - 1, clamped);
  state.t = t;
  if (t > plan.leader.duration()) state.accel = 0.0;  // holding at the goal
  return state;
}

Plan make_plan(const Scenario& scenario) {
  scenario.validate();
  Path path = make_path(scenario.leader);
  ArcLengthTable arc(path);
  MotionProfile profile = MotionProfile::trapezoidal(arc.length(), scenario.leader.max_speed, scenario.leader.max_accel);
  Plan plan{scenario, LeaderTrajectory(std::move(arc), std::move(profile), scenario.robot.wheel_base), {}, {}, {}};
  plan.times = sample_times(plan.leader.duration(), scenario.sim.dt);
  const double wheel_base = scenario.robot.wheel_base;

  RobotPlan leader{"leader", Eigen::Vector2d::Zero(), "", {}, {}, 0.0, 0.0, {}};
  leader.states.reserve(plan.times.size());
  for (const double t : plan.times) {
    leader.states.push_back(plan.leader.state_at(t));
    leader.paper.push_back(plan.leader.paper_at(t));
  }
  plan.robots.push_back(std::move(leader));

  plan.followers = formation_followers(scenario.formation);
  const std::vector<FollowerSpec>& followers = plan.followers;
  const FrameEvaluator frames(plan.leader, followers, wheel_base);
  for (std::size_t i = 0; i < followers.size(); ++i) {
    RobotPlan robot{followers[i].name, followers[i].offset, followers[i].leader, {}, {}, 0.0, 0.0, {}};
    robot.states.reserve(plan.times.size());
    std::vector<Eigen::Vector2d> positions;
    positions.reserve(plan.times.size());
    for (std::size_t k = 0; k < plan.times.size(); ++k) {
      const ReferenceState state = frames.reference(i, plan.times[k]);
      robot.states.push_back(state);
      positions.emplace_back(state.x, state.y);
    }
    robot.paper = paper_follower_velocities(positions, plan.times, wheel_base);
    plan.robots.push_back(std::move(robot));
  }

  for (RobotPlan& robot : plan.robots) {
    for (const ReferenceState& state : robot.states) {
      robot.max_speed = std::max(robot.max_speed, std::abs(state.v));
      robot.max_wheel_speed = std::max({robot.max_wheel_speed, std::abs(state.v_left), std::abs(state.v_right)});
    }
    robot.violations = find_violations(robot.states, scenario.robot);
  }
  return plan;
}

}  // namespace formation
