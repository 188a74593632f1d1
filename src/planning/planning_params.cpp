#include "formation/planning/planning_params.hpp"

#include <cmath>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"

namespace formation {

std::string to_string(TimeScaling scaling) { return enum_name<TimeScaling>(kTimeScalingNames, scaling); }

const std::vector<Key<LeaderParams>>& LeaderParams::keys() {
  using P = LeaderParams;
  static const std::vector<Key<P>> keys{
      real_key<P>("start.x", "m", "leader's start position", kCoordinate, [](P& p) -> double& { return p.start.x; }),
      real_key<P>("start.y", "m", "", kCoordinate, [](P& p) -> double& { return p.start.y; }),
      angle_key<P>("start.heading_deg", "θ1, counter-clockwise from +x",
                   [](P& p) -> double& { return p.start.heading; }),
      real_key<P>("goal.x", "m", "leader's goal position", kCoordinate, [](P& p) -> double& { return p.goal.x; }),
      real_key<P>("goal.y", "m", "", kCoordinate, [](P& p) -> double& { return p.goal.y; }),
      angle_key<P>("goal.heading_deg", "θ2", [](P& p) -> double& { return p.goal.heading; }),
      choice_key<P, PathKind>("path",
                              "path between the poses (cubic: the paper's y(x), eq 1-2; auto: a route the whole "
                              "formation can drive round the obstacles, through any waypoints)",
                              kPathKindNames, &P::path),
      real_key<P>("max_speed", "m/s", "V_max of the trapezoidal profile", kSpeed, &P::max_speed),
      real_key<P>("max_accel", "m/s^2", "a_max of the trapezoidal profile", kAccel, &P::max_accel),
      list_key<P>("waypoints", "", "[{x, y, heading_deg (optional)}] between start and goal (hermite, quintic, auto)",
                  kMaxWaypoints, "x, y in " + kCoordinate.text() + " m; heading_deg in " + kHeading.text(),
                  &P::waypoints),
      choice_key<P, TimeScaling>("time_scaling", "auto: slow the leader where a robot would break a wheel limit",
                                 kTimeScalingNames, &P::time_scaling),
  };
  return keys;
}

void LeaderParams::validate(const std::string& prefix) const {
  validate_keys(*this, prefix, keys());
  // A closed route (a loop back to the start) goes somewhere through its waypoints.
  if (start.x == goal.x && start.y == goal.y && waypoints.empty()) {
    throw ParameterError(join_key(prefix, "goal"), "(" + format_value(goal.x) + ", " + format_value(goal.y) +
                                                       ") equals the start: the leader has nowhere to go "
                                                       "(a closed route needs leader.waypoints)");
  }
  for (std::size_t i = 0; i < waypoints.size(); ++i) {
    const std::string key = join_key(prefix, "waypoints[" + std::to_string(i) + "]");
    require_within(key + ".x", waypoints[i].x, kCoordinate, "m");
    require_within(key + ".y", waypoints[i].y, kCoordinate, "m");
    if (waypoints[i].heading) {
      if (std::string refusal = angle_refusal(*waypoints[i].heading, kHeading); !refusal.empty()) {
        throw ParameterError(key + ".heading_deg", refusal);
      }
    }
  }
  if (!waypoints.empty() && path == PathKind::cubic) {
    throw ParameterError(join_key(prefix, "waypoints"), "a route needs leader.path: hermite or quintic, not cubic");
  }
  // The path's geometry is part of the scenario's validity: refuse before any work (docs/design.md, defect 1 for the
  // cubic; coincident points and legs that would reverse for a route). auto's route depends on the obstacles and the
  // formation: planning finds it, or refuses.
  if (path == PathKind::cubic) {
    static_cast<void>(solve_cubic_coefficients(start, goal));
  } else if (path != PathKind::automatic) {
    static_cast<void>(route_poses(path, start, waypoints, goal));
  } else {
    // auto joins the points with legs of its own; neighbours that coincide would leave a leg of no length.
    for (std::size_t i = 0; i <= waypoints.size(); ++i) {
      const double x = i < waypoints.size() ? waypoints[i].x : goal.x;
      const double y = i < waypoints.size() ? waypoints[i].y : goal.y;
      const double px = i == 0 ? start.x : waypoints[i - 1].x;
      const double py = i == 0 ? start.y : waypoints[i - 1].y;
      if (std::hypot(x - px, y - py) < 1e-9) {
        throw ParameterError(i < waypoints.size() ? join_key(prefix, "waypoints[" + std::to_string(i) + "]")
                                                  : join_key(prefix, "goal"),
                             "(" + format_value(x) + ", " + format_value(y) +
                                 ") coincides with the previous point of the route");
      }
    }
  }
}

const std::vector<Key<RobotParams>>& RobotParams::keys() {
  using P = RobotParams;
  static const std::vector<Key<P>> keys{
      real_key<P>("wheel_base", "m", "l, distance between the wheels", positive(1e-3, 100.0), &P::wheel_base),
      real_key<P>("max_wheel_speed", "m/s", "limit of every wheel", kSpeed, &P::max_wheel_speed),
      real_key<P>("max_wheel_accel", "m/s^2", "limit of every wheel", kAccel, &P::max_wheel_accel),
      real_key<P>("min_separation", "m", "a plan whose robots come closer is refused; closer in a run: a near miss",
                  bounds(0.0, 1e4), &P::min_separation),
      real_key<P>("radius", "m", "each robot's footprint: closer than twice it in a run, two robots collide",
                  bounds(1e-3, 100.0), &P::radius),
      real_key<P>("clearance", "m",
                  "room each robot's footprint keeps from every obstacle and the arena's walls; a plan with less is "
                  "refused",
                  bounds(0.0, 1e4), &P::clearance),
  };
  return keys;
}

void RobotParams::validate(const std::string& prefix) const { validate_keys(*this, prefix, keys()); }

void PlanningParams::validate() const {
  leader.validate();
  robot.validate();
  formation.validate();
  obstacles.validate();
  require_positive("dt", dt);
  require_positive("max_samples", max_samples);
}

}  // namespace formation
