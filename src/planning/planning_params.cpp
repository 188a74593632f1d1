#include "formation/planning/planning_params.hpp"

#include <cmath>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"

namespace formation {
namespace {

// The ranges the scenario file's key table documents (src/io/scenario_file.cpp), checked here too for
// parameters built in code: beyond them the planner's products (v²/a, lengths × samples) lose meaning.
constexpr double kMaxCoordinate = 1e6;  // m
constexpr double kMaxSpeed = 100.0;     // m/s
constexpr double kMaxAccel = 1000.0;    // m/s²
constexpr double kMinRate = 1e-3;       // m/s and m/s², the smallest speed and acceleration limits
constexpr std::size_t kMaxWaypoints = 1000;

void require_coordinate(const std::string& key, double value) {
  require_finite(key, value);
  require_in_range(key, value, -kMaxCoordinate, kMaxCoordinate);
}

// A heading is given in degrees in the file: its range, [-360, 360], is said in degrees.
void require_heading(const std::string& key, double heading) {
  require_finite(key, heading);
  if (std::abs(heading) > deg_to_rad(360.0)) {
    throw ParameterError(key, format_value(rad_to_deg(heading)) + " deg must be within [-360, 360] deg");
  }
}

}  // namespace

std::string to_string(TimeScaling scaling) { return enum_name<TimeScaling>(kTimeScalingNames, scaling); }

void LeaderParams::validate(const std::string& prefix) const {
  require_coordinate(join_key(prefix, "start.x"), start.x);
  require_coordinate(join_key(prefix, "start.y"), start.y);
  require_heading(join_key(prefix, "start.heading_deg"), start.heading);
  require_coordinate(join_key(prefix, "goal.x"), goal.x);
  require_coordinate(join_key(prefix, "goal.y"), goal.y);
  require_heading(join_key(prefix, "goal.heading_deg"), goal.heading);
  // A closed route (a loop back to the start) goes somewhere through its waypoints.
  if (start.x == goal.x && start.y == goal.y && waypoints.empty()) {
    throw ParameterError(join_key(prefix, "goal"), "(" + format_value(goal.x) + ", " + format_value(goal.y) +
                                                       ") equals the start: the leader has nowhere to go "
                                                       "(a closed route needs leader.waypoints)");
  }
  if (waypoints.size() > kMaxWaypoints) {
    throw ParameterError(join_key(prefix, "waypoints"), std::to_string(waypoints.size()) + " items given, at most " +
                                                            std::to_string(kMaxWaypoints) + " are allowed");
  }
  for (std::size_t i = 0; i < waypoints.size(); ++i) {
    const std::string key = join_key(prefix, "waypoints[" + std::to_string(i) + "]");
    require_coordinate(key + ".x", waypoints[i].x);
    require_coordinate(key + ".y", waypoints[i].y);
    if (waypoints[i].heading) require_heading(key + ".heading_deg", *waypoints[i].heading);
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
  require_in_range(join_key(prefix, "max_speed"), max_speed, kMinRate, kMaxSpeed);
  require_in_range(join_key(prefix, "max_accel"), max_accel, kMinRate, kMaxAccel);
}

void RobotParams::validate(const std::string& prefix) const {
  require_positive(join_key(prefix, "wheel_base"), wheel_base);
  require_positive(join_key(prefix, "max_wheel_speed"), max_wheel_speed);
  require_positive(join_key(prefix, "max_wheel_accel"), max_wheel_accel);
  require_non_negative(join_key(prefix, "min_separation"), min_separation);
  require_in_range(join_key(prefix, "wheel_base"), wheel_base, 1e-3, 100.0);
  require_in_range(join_key(prefix, "max_wheel_speed"), max_wheel_speed, kMinRate, kMaxSpeed);
  require_in_range(join_key(prefix, "max_wheel_accel"), max_wheel_accel, kMinRate, kMaxAccel);
  require_in_range(join_key(prefix, "min_separation"), min_separation, 0.0, 1e4);
  require_positive(join_key(prefix, "radius"), radius);
  require_in_range(join_key(prefix, "radius"), radius, 1e-3, 100.0);
}

void PlanningParams::validate() const {
  leader.validate();
  robot.validate();
  formation.validate();
  require_positive("dt", dt);
  require_positive("max_samples", max_samples);
}

}  // namespace formation
