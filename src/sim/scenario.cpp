#include "formation/sim/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <unordered_set>

#include "formation/core/validation.hpp"

namespace formation {
namespace {

// The ranges the scenario file's key table documents (src/io/scenario_file.cpp), checked here too for
// scenarios built in code.
constexpr double kMinDt = 1e-5;            // s: below it a run of any length is only round-off
constexpr double kMaxTime = 1e6;           // s: sim.duration and every fault time (11.6 days)
constexpr double kMaxSettle = 1e5;         // s: sim.settle_time and faults.recovery_hold
constexpr double kMaxDisplacement = 1e4;   // m: a push
constexpr double kMaxNoise = 1e3;          // m/s: control.odometry_noise
constexpr std::size_t kMaxFaults = 1000;   // items of each fault list

void require_list_length(const std::string& key, std::size_t size, std::size_t limit) {
  if (size > limit) {
    throw ParameterError(key, std::to_string(size) + " items given, at most " + std::to_string(limit) + " are allowed");
  }
}


}  // namespace

void SimParams::validate(const std::string& prefix) const {
  require_positive(join_key(prefix, "dt"), dt);
  if (dt > 0.1) throw ParameterError(join_key(prefix, "dt"), format_value(dt) + " s must be at most 0.1 s");
  if (dt < kMinDt) {
    throw ParameterError(join_key(prefix, "dt"), format_value(dt) + " s must be at least " + format_value(kMinDt) + " s");
  }
  if (duration) {
    require_positive(join_key(prefix, "duration"), *duration);
    require_in_range(join_key(prefix, "duration"), *duration, kMinDt, kMaxTime);
    // A run takes at least one step.
    if (*duration < dt) {
      throw ParameterError(join_key(prefix, "duration"), format_value(*duration) + " s is shorter than one step (" +
                                                             join_key(prefix, "dt") + " = " + format_value(dt) + " s)");
    }
  }
  require_non_negative(join_key(prefix, "settle_time"), settle_time);
  require_in_range(join_key(prefix, "settle_time"), settle_time, 0.0, kMaxSettle);
  require_non_negative("control.odometry_noise", odometry_noise);  // the file keeps it with the control keys
  require_in_range("control.odometry_noise", odometry_noise, 0.0, kMaxNoise);
}

void FaultParams::validate(const std::string& prefix) const {
  require_list_length(join_key(prefix, "pushes"), pushes.size(), kMaxFaults);
  require_list_length(join_key(prefix, "anchor_failures"), anchor_failures.size(), kMaxFaults);
  require_list_length(join_key(prefix, "outliers"), outliers.size(), kMaxFaults);
  for (std::size_t i = 0; i < pushes.size(); ++i) {
    const std::string key = join_key(prefix, "pushes[" + std::to_string(i) + "]");
    require_non_negative(key + ".time", pushes[i].time);
    require_finite(key + ".dx", pushes[i].displacement.x());
    require_finite(key + ".dy", pushes[i].displacement.y());
    require_in_range(key + ".time", pushes[i].time, 0.0, kMaxTime);
    require_in_range(key + ".dx", pushes[i].displacement.x(), -kMaxDisplacement, kMaxDisplacement);
    require_in_range(key + ".dy", pushes[i].displacement.y(), -kMaxDisplacement, kMaxDisplacement);
  }
  for (std::size_t i = 0; i < anchor_failures.size(); ++i) {
    const std::string key = join_key(prefix, "anchor_failures[" + std::to_string(i) + "].time");
    require_non_negative(key, anchor_failures[i].time);
    require_in_range(key, anchor_failures[i].time, 0.0, kMaxTime);
  }
  for (std::size_t i = 0; i < outliers.size(); ++i) {
    const std::string key = join_key(prefix, "outliers[" + std::to_string(i) + "]");
    require_non_negative(key + ".start", outliers[i].start);
    require_less(key + ".start", outliers[i].start, key + ".end", outliers[i].end);
    require_in_range(key + ".end", outliers[i].end, 0.0, kMaxTime);
    require_in_range(key + ".probability", outliers[i].probability, 0.0, 1.0);
  }
  require_positive(join_key(prefix, "recovery_tolerance"), recovery_tolerance);
  require_in_range(join_key(prefix, "recovery_tolerance"), recovery_tolerance, 1e-6, kMaxDisplacement);
  require_non_negative(join_key(prefix, "recovery_hold"), recovery_hold);
  require_in_range(join_key(prefix, "recovery_hold"), recovery_hold, 0.0, kMaxSettle);
}

void OutputParams::validate(const std::string& prefix) const {
  require_non_negative(join_key(prefix, "rate"), rate);
  for (std::size_t i = 0; i < robots.size(); ++i) {
    const std::string key = join_key(prefix, "robots") + "[" + std::to_string(i) + "]";
    if (std::find(robots.begin(), robots.begin() + static_cast<std::ptrdiff_t>(i), robots[i]) != robots.begin() + static_cast<std::ptrdiff_t>(i)) {
      throw ParameterError(key, robots[i] + " is listed twice");
    }
  }
}

std::size_t output_stride(const Scenario& scenario) {
  if (scenario.output.rate <= 0.0) return 1;
  return std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(1.0 / (scenario.output.rate * scenario.sim.dt))));
}

std::vector<bool> output_robots(const Scenario& scenario, const Plan& plan) {
  const std::vector<std::string>& names = scenario.output.robots;
  if (names.empty()) return {};
  std::vector<bool> chosen(plan.robots.size(), false);
  std::unordered_map<std::string, std::size_t> index;
  for (std::size_t r = 0; r < plan.robots.size(); ++r) index.emplace(plan.robots[r].name, r);
  for (std::size_t i = 0; i < names.size(); ++i) {
    const auto found = index.find(names[i]);
    if (found == index.end()) {
      throw ParameterError("output.robots[" + std::to_string(i) + "]", names[i] + " is not a robot of the formation");
    }
    chosen[found->second] = true;
  }
  return chosen;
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
  output.validate("output");
  if (!output.robots.empty()) {
    // Refused before any work: the formation's names are known without planning.
    std::unordered_set<std::string> names{std::string(kLeaderName)};
    for (const FollowerSpec& follower : formation_followers(formation)) names.insert(follower.name);
    for (std::size_t i = 0; i < output.robots.size(); ++i) {
      if (!names.contains(output.robots[i])) {
        throw ParameterError("output.robots[" + std::to_string(i) + "]", output.robots[i] + " is not a robot of the formation");
      }
    }
  }
  // Cross-checks that need more than one section.
  if (output.rate * sim.dt > 1.0 + 1e-9) {
    throw ParameterError("output.rate", format_value(output.rate) + " Hz is more than one row per sim.dt step: at most " +
                                            format_value(1.0 / sim.dt) + " Hz");
  }
  // At most one UWB fix per control step: the ranging period is a whole number of steps.
  if (uwb.rate * sim.dt > 1.0 + 1e-9) {
    throw ParameterError("uwb.rate", format_value(uwb.rate) + " Hz is more than one fix per control step: at most 1/sim.dt = " +
                                         format_value(1.0 / sim.dt) + " Hz");
  }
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
    // The name is not repeated unless it is a robot name: it may hold anything, newlines included.
    if (!is_robot_name(name)) {
      throw ParameterError("faults.pushes[" + std::to_string(i) + "].robot",
                           "is not a robot name: " + std::string(kRobotNameRule));
    }
    const bool known = name == "leader" || std::any_of(followers.begin(), followers.end(),
                                                        [&](const FollowerSpec& f) { return f.name == name; });
    if (!known) {
      throw ParameterError("faults.pushes[" + std::to_string(i) + "].robot", "\"" + name + "\" is not a robot of this formation");
    }
  }
}

Plan plan_scenario(const Scenario& scenario, const PlanProgress& progress, double max_samples) {
  scenario.validate();
  try {
    return make_plan(scenario.planning(max_samples), progress);
  } catch (const ParameterError& error) {
    // The planner's step is the file's sim.dt; its other keys are the file's already.
    if (error.field() != "dt") throw;
    const std::string what = error.what();
    throw ParameterError("sim.dt", what.substr(what.find(": ") + 2));
  }
}

void require_runnable(const Scenario& scenario, const Plan& plan, double max_samples) {
  const double end = run_duration(scenario, plan);
  const double samples = (std::floor(end / scenario.sim.dt) + 2.0) * static_cast<double>(plan.robots.size());
  if (!(samples <= max_samples)) {
    const std::string key = scenario.sim.duration ? "sim.duration" : "sim.dt";
    throw ParameterError(key, "a run of " + format_value(end) + " s in steps of " + format_value(scenario.sim.dt) +
                                  " s for " + std::to_string(plan.robots.size()) + " robots would need " +
                                  format_value(samples) + " samples (limit " + format_value(max_samples) +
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
  PlanSampler sampler(plan);
  for (const ReferenceState& start : sampler.at(0.0)) poses.push_back({start.x, start.y, start.heading});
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
