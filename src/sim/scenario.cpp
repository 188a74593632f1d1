#include "formation/sim/scenario.hpp"

#include <algorithm>
#include <cmath>

#include "formation/core/validation.hpp"

namespace formation {

void SimParams::validate(const std::string& prefix) const {
  require_positive(join_key(prefix, "dt"), dt);
  if (dt > 0.1) throw ParameterError(join_key(prefix, "dt"), format_value(dt) + " s must be at most 0.1 s");
  if (duration) require_positive(join_key(prefix, "duration"), *duration);
  require_non_negative(join_key(prefix, "settle_time"), settle_time);
  require_non_negative("control.odometry_noise", odometry_noise);  // the file keeps it with the control keys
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

Plan make_plan(const Scenario& scenario) {
  scenario.validate();
  try {
    return make_plan(scenario.planning());
  } catch (const ParameterError& error) {
    // The planner's step is the file's sim.dt; its other keys are the file's already.
    if (error.field() != "dt") throw;
    const std::string what = error.what();
    throw ParameterError("sim.dt", what.substr(what.find(": ") + 2));
  }
}

void require_runnable(const Scenario& scenario, const Plan& plan) {
  const double end = run_duration(scenario, plan);
  const double samples = (std::floor(end / scenario.sim.dt) + 2.0) * static_cast<double>(plan.robots.size());
  if (!(samples <= scenario.max_samples)) {
    const std::string key = scenario.sim.duration ? "sim.duration" : "sim.dt";
    throw ParameterError(key, "a run of " + format_value(end) + " s in steps of " + format_value(scenario.sim.dt) +
                                  " s for " + std::to_string(plan.robots.size()) + " robots would need " +
                                  format_value(samples) + " samples (limit " + format_value(scenario.max_samples) +
                                  ", raise it with --max-samples)");
  }
  // A fault outside the run would be reported as never recovered.
  const auto inside = [&](const std::string& key, double time) {
    if (time >= end) {
      throw ParameterError(key, format_value(time) + " s is not before the run's end at " + format_value(end) +
                                    " s (sim.duration, or the plan's duration plus sim.settle_time)");
    }
  };
  const FaultParams& faults = scenario.faults;
  for (std::size_t i = 0; i < faults.pushes.size(); ++i) inside("faults.pushes[" + std::to_string(i) + "].time", faults.pushes[i].time);
  for (std::size_t i = 0; i < faults.anchor_failures.size(); ++i) {
    inside("faults.anchor_failures[" + std::to_string(i) + "].time", faults.anchor_failures[i].time);
  }
  for (std::size_t i = 0; i < faults.outliers.size(); ++i) inside("faults.outliers[" + std::to_string(i) + "].start", faults.outliers[i].start);
}

std::vector<Pose2> initial_poses(const Plan& plan) {
  std::vector<Pose2> poses;
  for (const RobotPlan& robot : plan.robots) {
    const ReferenceState& start = robot.states.front();
    poses.push_back({start.x, start.y, start.heading});
  }
  return poses;
}

double run_duration(const Scenario& scenario, const Plan& plan) {
  // A whole number of steps: the world always advances by sim.dt.
  const double dt = scenario.sim.dt;
  const double wanted = scenario.sim.duration.value_or(plan.leader.duration() + scenario.sim.settle_time);
  return std::ceil(wanted / dt - 1e-9) * dt;
}

std::size_t ranging_period(const Scenario& scenario) {
  return std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(1.0 / (scenario.uwb.rate * scenario.sim.dt))));
}

}  // namespace formation
