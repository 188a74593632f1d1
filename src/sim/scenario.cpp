#include "formation/sim/scenario.hpp"

#include <algorithm>
#include <cmath>

#include "formation/core/validation.hpp"
#include "formation/localization/localizer.hpp"
#include "formation/planning/plan_work.hpp"
#include "formation/sim/run_summary.hpp"

namespace formation {

const std::vector<Key<SimParams>>& SimParams::keys() {
  using P = SimParams;
  static const std::vector<Key<P>> keys = [] {
    std::vector<Key<P>> k{
        // At most 0.1 s, the control step the tracking and the wheel PIDs were designed for; at least
        // 10 µs, below which a run of any length is only round-off.
        real_key<P>("dt", "s", "sampling and control step", positive(1e-5, 0.1), &P::dt),
        optional_key<P>("duration", "s", "simulated time (null: the plan's duration plus sim.settle_time)",
                        positive(1e-5, 1e6, "at least sim.dt"), &P::duration),
        real_key<P>("settle_time", "s", "simulated after the plan ends", bounds(0.0, 1e5), &P::settle_time),
        seed_key<P>("seed", "seeds every random generator: same seed, same outputs", &P::seed),
        real_key<P>("odometry_noise", "m/s", "sigma of each wheel encoder's speed", kNoise, &P::odometry_noise),
    };
    k.back().section = "control";  // the file keeps it with the control keys
    return k;
  }();
  return keys;
}

void SimParams::validate(const std::string& prefix) const {
  validate_keys(*this, prefix, keys());
  // A run takes at least one step.
  if (duration && *duration < dt) {
    throw ParameterError(join_key(prefix, "duration"), format_value(*duration) + " s is shorter than one step (" +
                                                           join_key(prefix, "dt") + " = " + format_value(dt) + " s)");
  }
}

const std::vector<Key<FaultParams>>& FaultParams::keys() {
  using P = FaultParams;
  static const std::vector<Key<P>> keys{
      list_key<P>("pushes", "", "[{robot, time (s), dx, dy (m)}]: a robot displaced at a time", kMaxFaults,
                  "robot: a robot's name; time in " + kFaultTime.text() + " s; dx, dy in " + kOffset.text() + " m",
                  &P::pushes),
      list_key<P>("anchor_failures", "", "[{anchor (index), time (s)}]: an anchor stops answering", kMaxFaults,
                  "anchor: an index into uwb.anchors; time in " + kFaultTime.text() + " s", &P::anchor_failures),
      list_key<P>("outliers", "", "[{start, end (s), probability}]: a burst of range outliers", kMaxFaults,
                  "start < end in " + kFaultTime.text() + " s; probability in " + kProbability.text(), &P::outliers),
      list_key<P>("silences", "",
                  "[{robot, time (s)}]: a robot's radio stops sending: its followers and neighbours hear it no more",
                  kMaxFaults, "robot: a robot's name; time in " + kFaultTime.text() + " s", &P::silences),
      real_key<P>("recovery_tolerance", "m", "recovered once the error is back within this", positive(1e-6, 1e4),
                  &P::recovery_tolerance),
      real_key<P>("recovery_hold", "s", "... and stays there this long", bounds(0.0, 1e5), &P::recovery_hold),
  };
  return keys;
}

void FaultParams::validate(const std::string& prefix) const {
  validate_keys(*this, prefix, keys());
  for (std::size_t i = 0; i < pushes.size(); ++i) {
    const std::string key = join_key(prefix, "pushes[" + std::to_string(i) + "]");
    require_within(key + ".time", pushes[i].time, kFaultTime, "s");
    require_within(key + ".dx", pushes[i].displacement.x(), kOffset, "m");
    require_within(key + ".dy", pushes[i].displacement.y(), kOffset, "m");
  }
  for (std::size_t i = 0; i < silences.size(); ++i) {
    require_within(join_key(prefix, "silences[" + std::to_string(i) + "].time"), silences[i].time, kFaultTime, "s");
  }
  for (std::size_t i = 0; i < anchor_failures.size(); ++i) {
    require_within(join_key(prefix, "anchor_failures[" + std::to_string(i) + "].time"), anchor_failures[i].time,
                   kFaultTime, "s");
  }
  for (std::size_t i = 0; i < outliers.size(); ++i) {
    const std::string key = join_key(prefix, "outliers[" + std::to_string(i) + "]");
    require_within(key + ".start", outliers[i].start, kFaultTime, "s");
    require_less(key + ".start", outliers[i].start, key + ".end", outliers[i].end);
    require_within(key + ".end", outliers[i].end, kFaultTime, "s");
    require_within(key + ".probability", outliers[i].probability, kProbability, "");
  }
}

const std::vector<Key<Scenario>>& Scenario::keys() {
  using S = Scenario;
  static const std::vector<Key<S>> keys = [] {
    std::vector<Key<S>> k;
    append_keys(k, "leader", LeaderParams::keys(), &S::leader);
    append_keys(k, "robot", RobotParams::keys(), &S::robot);
    append_keys(k, "formation", FormationParams::keys(), &S::formation);
    append_keys(k, "sim", SimParams::keys(), &S::sim);
    append_keys(k, "uwb", UwbParams::keys(), &S::uwb);
    append_keys(k, "motor", MotorConfig::keys(), &S::motor);
    append_keys(k, "pid", WheelPidGains::keys(), &S::pid);
    append_keys(k, "control", ControlParams::keys(), &S::control);
    append_keys(k, "ekf", EkfParams::keys(), &S::ekf);
    append_keys(k, "faults", FaultParams::keys(), &S::faults);
    append_keys(k, "", ObstacleParams::keys(), &S::obstacles);
    append_keys(k, "safety", SafetyParams::keys(), &S::safety);
    // The file keeps the wheel mode (the Scenario's own) and the encoder noise (SimParams') with the
    // control keys, after the gains.
    std::vector<Key<S>> moved{choice_key<S, WheelControlMode>("control.wheels",
                                                              "pid, or feedforward_only (the paper's \"without PID\")",
                                                              kWheelControlModeNames, &S::wheels)};
    const auto noise =
        std::find_if(k.begin(), k.end(), [](const Key<S>& key) { return key.name == "control.odometry_noise"; });
    moved.push_back(*noise);
    k.erase(noise);
    const auto gains =
        std::find_if(k.begin(), k.end(), [](const Key<S>& key) { return key.name == "control.k_theta"; });
    k.insert(gains + 1, moved.begin(), moved.end());
    return k;
  }();
  return keys;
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
  validate_localization(uwb, ekf);
  faults.validate("faults");
  obstacles.validate();
  safety.validate("safety");
  // Cross-checks that need more than one section.
  if (control.mode == ControlMode::open_loop &&
      (!formation.transitions.empty() || formation.reshape == ReshapeMode::automatic)) {
    throw ParameterError("control.mode", "open_loop (the paper's followers, eq 22-25) keeps every offset fixed; "
                                         "a formation that changes shape needs closed_loop");
  }
  // At most one UWB fix per control step: the ranging period is a whole number of steps.
  if (uwb.rate * sim.dt > 1.0 + 1e-9) {
    throw ParameterError("uwb.rate", format_value(uwb.rate) +
                                         " Hz is more than one fix per control step: at most 1/sim.dt = " +
                                         format_value(1.0 / sim.dt) + " Hz");
  }
  // A parent's broadcasts fall on control steps, a whole number of them apart, so that they do not drift.
  if (control.broadcast_rate) {
    const double rate = *control.broadcast_rate;
    const double steps = 1.0 / (rate * sim.dt);
    if (steps < 1.0 - 1e-9) {
      throw ParameterError("control.broadcast_rate", format_value(rate) +
                                                         " Hz is more than one broadcast per control step: at most "
                                                         "1/sim.dt = " +
                                                         format_value(1.0 / sim.dt) + " Hz");
    }
    if (std::abs(steps - std::round(steps)) > 1e-6 * steps) {
      throw ParameterError("control.broadcast_rate",
                           format_value(rate) + " Hz is not a whole number of control steps per broadcast (1/(rate " +
                               "x sim.dt) = " + format_value(steps) + "): 1/sim.dt divided by a whole number, e.g. " +
                               format_value(1.0 / sim.dt) + ", " + format_value(0.5 / sim.dt) + " or " +
                               format_value(0.1 / sim.dt) + " Hz");
    }
  }
  for (std::size_t i = 0; i < faults.anchor_failures.size(); ++i) {
    if (faults.anchor_failures[i].anchor >= uwb.anchors.size()) {
      throw ParameterError("faults.anchor_failures[" + std::to_string(i) + "].anchor",
                           std::to_string(faults.anchor_failures[i].anchor) +
                               " is not an anchor index (uwb.anchors has " + std::to_string(uwb.anchors.size()) + ")");
    }
  }
  const std::vector<FollowerSpec> followers = formation_followers(formation);
  const auto require_robot = [&](const std::string& key, const std::string& name) {
    // The name is not repeated unless it is a robot name: it may hold anything, newlines included.
    if (!is_robot_name(name)) throw ParameterError(key, "is not a robot name: " + std::string(kRobotNameRule));
    const bool known = name == "leader" || std::any_of(followers.begin(), followers.end(),
                                                       [&](const FollowerSpec& f) { return f.name == name; });
    if (!known) throw ParameterError(key, "\"" + name + "\" is not a robot of this formation");
  };
  for (std::size_t i = 0; i < faults.pushes.size(); ++i)
    require_robot("faults.pushes[" + std::to_string(i) + "].robot", faults.pushes[i].robot);
  for (std::size_t i = 0; i < faults.silences.size(); ++i)
    require_robot("faults.silences[" + std::to_string(i) + "].robot", faults.silences[i].robot);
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
  const double steps = std::floor(end / scenario.sim.dt) + 2.0;
  const double robot_steps = steps * static_cast<double>(plan.robots.size());
  const std::string run = "a run of " + format_value(end) + " s in steps of " + format_value(scenario.sim.dt) +
                          " s for " + std::to_string(plan.robots.size()) + " robots";
  const std::string limit = "limit " + format_value(max_samples) + ", raise it with --max-samples";
  if (!(robot_steps <= max_samples)) {
    const std::string key = scenario.sim.duration ? "sim.duration" : "sim.dt";
    throw ParameterError(key, run + " would need " + format_value(robot_steps) + " samples (" + limit + ")");
  }
  // The pairs RunMetrics checks each step, counted no further than the budget's room for them.
  const double room = (max_samples - robot_steps) / (steps * kPairCheckUnits);
  const RunPairs pairs =
      run_pairs(scenario, plan, static_cast<std::size_t>(std::min(room, static_cast<double>(kMaxRunPairs))) + 1);
  const std::size_t checked = pairs.proximity + pairs.formation;
  const double units = robot_steps + steps * kPairCheckUnits * static_cast<double>(checked);
  if (!(units <= max_samples) || checked > kMaxRunPairs) {
    const bool radius = 2.0 * scenario.robot.radius >= scenario.robot.min_separation;
    const std::string key =
        pairs.proximity >= pairs.formation
            ? (radius ? "robot.radius" : "robot.min_separation")
            : (scenario.formation.shape == FormationShape::custom ? "formation.followers" : "formation.count");
    const std::string within = radius ? "2 × robot.radius = " + format_value(2.0 * scenario.robot.radius)
                                      : "robot.min_separation = " + format_value(scenario.robot.min_separation);
    throw ParameterError(
        key, run + " would need at least " + format_value(units) + " samples: " + format_value(robot_steps) +
                 " robot-steps and, each step, " + std::to_string(pairs.proximity) + " pairs within " + within +
                 " m (+ " + format_value(kProximityMargin) + " m) and " + std::to_string(pairs.formation) +
                 " formation pairs (summary.json's pairs) at " + format_value(kPairCheckUnits) + " each (" + limit +
                 "; at most " + std::to_string(kMaxRunPairs) + " pairs in any case)");
  }
  // A fault outside the run would be reported as never recovered.
  const auto inside = [&](const std::string& key, double time) {
    if (time >= end) {
      throw ParameterError(key, format_value(time) + " s is not before the run's end at " + format_value(end) +
                                    " s (sim.duration, or the plan's duration plus sim.settle_time)");
    }
  };
  const FaultParams& faults = scenario.faults;
  for (std::size_t i = 0; i < faults.pushes.size(); ++i)
    inside("faults.pushes[" + std::to_string(i) + "].time", faults.pushes[i].time);
  for (std::size_t i = 0; i < faults.silences.size(); ++i)
    inside("faults.silences[" + std::to_string(i) + "].time", faults.silences[i].time);
  for (std::size_t i = 0; i < faults.anchor_failures.size(); ++i) {
    inside("faults.anchor_failures[" + std::to_string(i) + "].time", faults.anchor_failures[i].time);
  }
  for (std::size_t i = 0; i < faults.outliers.size(); ++i)
    inside("faults.outliers[" + std::to_string(i) + "].start", faults.outliers[i].start);
}

std::vector<Pose2> initial_poses(const Plan& plan) {
  std::vector<Pose2> poses;
  PlanSampler sampler(plan);
  for (const ReferenceState& start : sampler.at(0.0)) poses.push_back({start.x, start.y, start.heading});
  return poses;
}

namespace {

// A whole number of steps: the world always advances by sim.dt.
double whole_steps(const Scenario& scenario, double plan_duration) {
  const double dt = scenario.sim.dt;
  const double wanted = scenario.sim.duration.value_or(plan_duration + scenario.sim.settle_time);
  return std::ceil(wanted / dt - 1e-9) * dt;
}

}  // namespace

double run_duration(const Scenario& scenario, const Plan& plan) {
  return whole_steps(scenario, plan.leader.duration());
}

double run_duration_before_planning(const Scenario& scenario) {
  return whole_steps(scenario, scenario.sim.duration ? 0.0 : unscaled_duration(scenario.planning()));
}

std::size_t broadcast_period(const Scenario& scenario) {
  return broadcast_period(scenario.control.broadcast_rate, scenario.control.mode, scenario.uwb.rate, scenario.sim.dt);
}

std::size_t ranging_period(const Scenario& scenario) {
  return std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(1.0 / (scenario.uwb.rate * scenario.sim.dt))));
}

}  // namespace formation
