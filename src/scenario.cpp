#include "formation/scenario.hpp"

#include "formation/validation.hpp"

namespace formation {

void LeaderParams::validate(const std::string& prefix) const {
  require_finite(join_key(prefix, "start.x"), start.x);
  require_finite(join_key(prefix, "start.y"), start.y);
  require_finite(join_key(prefix, "start.heading_deg"), start.heading);
  require_finite(join_key(prefix, "goal.x"), goal.x);
  require_finite(join_key(prefix, "goal.y"), goal.y);
  require_finite(join_key(prefix, "goal.heading_deg"), goal.heading);
  if (start.x == goal.x && start.y == goal.y) {
    throw ParameterError(join_key(prefix, "goal"), "(" + format_value(goal.x) + ", " + format_value(goal.y) +
                                                       ") equals the start: the leader has nowhere to go");
  }
  // The cubic's domain is part of the scenario's validity: refuse before any work (DESIGN item 1).
  if (path == PathKind::cubic) static_cast<void>(solve_cubic_coefficients(start, goal));
  require_positive(join_key(prefix, "max_speed"), max_speed);
  require_positive(join_key(prefix, "max_accel"), max_accel);
}

void RobotParams::validate(const std::string& prefix) const {
  require_positive(join_key(prefix, "wheel_base"), wheel_base);
  require_positive(join_key(prefix, "max_wheel_speed"), max_wheel_speed);
}

void SimParams::validate(const std::string& prefix) const { require_positive(join_key(prefix, "dt"), dt); }

void Scenario::validate() const {
  leader.validate();
  robot.validate();
  formation.validate();
  sim.validate();
}

}  // namespace formation
