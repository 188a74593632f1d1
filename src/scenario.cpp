#include "formation/scenario.hpp"

#include <algorithm>

#include "formation/validation.hpp"

namespace formation {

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
  // The path's geometry is part of the scenario's validity: refuse before any work (DESIGN item 1 for the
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

std::string to_string(TimeScaling scaling) { return scaling == TimeScaling::automatic ? "auto" : "none"; }

void SimParams::validate(const std::string& prefix) const {
  require_positive(join_key(prefix, "dt"), dt);
  if (dt > 0.1) throw ParameterError(join_key(prefix, "dt"), format_value(dt) + " s must be at most 0.1 s");
  if (duration) require_positive(join_key(prefix, "duration"), *duration);
  require_non_negative(join_key(prefix, "settle_time"), settle_time);
}

DriveParams MotorConfig::simulated_drive(double wheel_base) const {
  return {apply_mismatch(nominal, left_mismatch), apply_mismatch(nominal, right_mismatch), body_mass, yaw_inertia,
          wheel_base};
}

DriveParams MotorConfig::nominal_drive(double wheel_base) const {
  return {nominal, nominal, body_mass, yaw_inertia, wheel_base};
}

void MotorConfig::validate(const std::string& prefix) const {
  nominal.validate(prefix);
  left_mismatch.validate(join_key(prefix, "left_mismatch"));
  right_mismatch.validate(join_key(prefix, "right_mismatch"));
  require_positive(join_key(prefix, "body_mass"), body_mass);
  require_positive(join_key(prefix, "yaw_inertia"), yaw_inertia);
}

UwbParams default_uwb() {
  UwbParams uwb;
  uwb.anchors = {{-20.0, -65.0, 3.0}, {120.0, -65.0, 3.0}, {120.0, 55.0, 3.0}, {-20.0, 55.0, 3.0}};
  return uwb;
}

EkfParams default_ekf() {
  EkfParams ekf;
  ekf.initial_position_std = 0.05;
  ekf.initial_heading_std = deg_to_rad(1.0);
  return ekf;
}

std::string to_string(ControlMode mode) { return mode == ControlMode::open_loop ? "open_loop" : "closed_loop"; }

void ControlParams::validate(const std::string& prefix) const {
  gains.validate(prefix);
  require_non_negative(join_key(prefix, "odometry_noise"), odometry_noise);
  require_positive(join_key(prefix, "leader_timeout"), leader_timeout);
  require_positive(join_key(prefix, "max_decel"), max_decel);
  require_non_negative(join_key(prefix, "open_loop_min_chord"), open_loop_min_chord);
}

void FaultParams::validate(const std::string& prefix) const {
  for (std::size_t i = 0; i < pushes.size(); ++i) {
    const std::string key = join_key(prefix, "pushes[" + std::to_string(i) + "]");
    require_non_negative(key + ".time", pushes[i].time);
    require_finite(key + ".dx", pushes[i].displacement.x());
    require_finite(key + ".dy", pushes[i].displacement.y());
  }
  for (std::size_t i = 0; i < anchor_failures.size(); ++i) {
    require_non_negative(join_key(prefix, "anchor_failures[" + std::to_string(i) + "].time"), anchor_failures[i].time);
  }
  for (std::size_t i = 0; i < outliers.size(); ++i) {
    const std::string key = join_key(prefix, "outliers[" + std::to_string(i) + "]");
    require_non_negative(key + ".start", outliers[i].start);
    require_less(key + ".start", outliers[i].start, key + ".end", outliers[i].end);
    require_in_range(key + ".probability", outliers[i].probability, 0.0, 1.0);
  }
  require_positive(join_key(prefix, "recovery_tolerance"), recovery_tolerance);
  require_non_negative(join_key(prefix, "recovery_hold"), recovery_hold);
}

void Scenario::validate() const {
  leader.validate();
  robot.validate();
  formation.validate();
  sim.validate();
  uwb.validate("uwb");
  motor.validate("motor");
  pid.validate("pid");
  control.validate("control");
  ekf.validate("ekf");
  faults.validate("faults");
  // Cross-checks that need more than one section.
  for (std::size_t i = 0; i < faults.anchor_failures.size(); ++i) {
    if (faults.anchor_failures[i].anchor >= uwb.anchors.size()) {
      throw ParameterError("faults.anchor_failures[" + std::to_string(i) + "].anchor",
                           std::to_string(faults.anchor_failures[i].anchor) + " is not an anchor index (uwb.anchors has " +
                               std::to_string(uwb.anchors.size()) + ")");
    }
  }
  const std::vector<FollowerSpec> followers = formation_followers(formation);
  for (std::size_t i = 0; i < faults.pushes.size(); ++i) {
    const std::string& name = faults.pushes[i].robot;
    const bool known = name == "leader" || std::any_of(followers.begin(), followers.end(),
                                                        [&](const FollowerSpec& f) { return f.name == name; });
    if (!known) {
      throw ParameterError("faults.pushes[" + std::to_string(i) + "].robot", "\"" + name + "\" is not a robot of this formation");
    }
  }
}

}  // namespace formation
