#include "formation/planning/planning_params.hpp"

#include "formation/core/validation.hpp"

namespace formation {

std::string to_string(TimeScaling scaling) { return enum_name<TimeScaling>(kTimeScalingNames, scaling); }

void LeaderParams::validate(const std::string& prefix) const {
  require_finite(join_key(prefix, "start.x"), start.x);
  require_finite(join_key(prefix, "start.y"), start.y);
  require_finite(join_key(prefix, "start.heading_deg"), start.heading);
  require_finite(join_key(prefix, "goal.x"), goal.x);
  require_finite(join_key(prefix, "goal.y"), goal.y);
  require_finite(join_key(prefix, "goal.heading_deg"), goal.heading);
  // A closed route (a loop back to the start) goes somewhere through its waypoints.
  if (start.x == goal.x && start.y == goal.y && waypoints.empty()) {
    throw ParameterError(join_key(prefix, "goal"), "(" + format_value(goal.x) + ", " + format_value(goal.y) +
                                                       ") equals the start: the leader has nowhere to go "
                                                       "(a closed route needs leader.waypoints)");
  }
  for (std::size_t i = 0; i < waypoints.size(); ++i) {
    const std::string key = join_key(prefix, "waypoints[" + std::to_string(i) + "]");
    require_finite(key + ".x", waypoints[i].x);
    require_finite(key + ".y", waypoints[i].y);
    if (waypoints[i].heading) require_finite(key + ".heading_deg", *waypoints[i].heading);
  }
  if (!waypoints.empty() && path == PathKind::cubic) {
    throw ParameterError(join_key(prefix, "waypoints"), "a route needs leader.path: hermite or quintic, not cubic");
  }
  // The path's geometry is part of the scenario's validity: refuse before any work (docs/design.md, defect 1 for the
  // cubic; coincident points and legs that would reverse for a route).
  if (path == PathKind::cubic) {
    static_cast<void>(solve_cubic_coefficients(start, goal));
  } else {
    static_cast<void>(route_poses(path, start, waypoints, goal));
  }
  require_positive(join_key(prefix, "max_speed"), max_speed);
  require_positive(join_key(prefix, "max_accel"), max_accel);
}

void RobotParams::validate(const std::string& prefix) const {
  require_positive(join_key(prefix, "wheel_base"), wheel_base);
  require_positive(join_key(prefix, "max_wheel_speed"), max_wheel_speed);
  require_positive(join_key(prefix, "max_wheel_accel"), max_wheel_accel);
  require_non_negative(join_key(prefix, "min_separation"), min_separation);
}

void PlanningParams::validate() const {
  leader.validate();
  robot.validate();
  formation.validate();
  require_positive("dt", dt);
  require_positive("max_samples", max_samples);
}

}  // namespace formation
