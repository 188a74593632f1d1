#include "formation/simulator.hpp"

#include <cmath>

namespace formation {

std::vector<Pose2> initial_poses(const Plan& plan) {
  std::vector<Pose2> poses;
  for (const RobotPlan& robot : plan.robots) {
    const ReferenceState& start = robot.states.front();
    poses.push_back({start.x, start.y, start.heading});
  }
  return poses;
}

double run_duration(const Plan& plan) {
  // A whole number of steps: the world always advances by sim.dt.
  const double dt = plan.scenario.sim.dt;
  const double wanted = plan.scenario.sim.duration.value_or(plan.leader.duration() + plan.scenario.sim.settle_time);
  return std::ceil(wanted / dt - 1e-9) * dt;
}

SimResult simulate(const Plan& plan, const std::function<void(double)>& progress) {
  const Scenario& scenario = plan.scenario;
  const std::vector<Pose2> starts = initial_poses(plan);
  std::vector<std::string> names;
  for (const RobotPlan& robot : plan.robots) names.push_back(robot.name);
  World world(scenario, names, starts);
  std::vector<RobotAgent> agents;
  for (std::size_t i = 0; i < plan.robots.size(); ++i) agents.emplace_back(plan, i, starts[i]);
  // followers_of[i]: the robots whose leader is robot i.
  std::vector<std::vector<std::size_t>> followers_of(plan.robots.size());
  for (std::size_t i = 1; i < plan.robots.size(); ++i) followers_of[plan.index_of(plan.robots[i].leader)].push_back(i);

  SimResult result;
  result.times = sample_times(run_duration(plan), scenario.sim.dt);
  result.robots.resize(plan.robots.size());
  for (std::size_t i = 0; i < plan.robots.size(); ++i) {
    RobotTrace& trace = result.robots[i];
    trace.name = names[i];
    for (auto* series : {&trace.truth, &trace.estimate}) series->reserve(result.times.size());
  }
  // The UWB rate as a whole number of control steps, so that ranging times do not drift.
  const auto ranging_period =
      std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(1.0 / (scenario.uwb.rate * scenario.sim.dt))));
  const std::size_t progress_every = std::max<std::size_t>(1, result.times.size() / 100);

  for (std::size_t k = 0; k < result.times.size(); ++k) {
    const double t = result.times[k];
    const bool ranging = k % ranging_period == 0;
    if (k > 0) {
      for (std::size_t i = 0; i < agents.size(); ++i) agents[i].on_odometry(world.odometry(i), t - result.times[k - 1]);
    }
    if (ranging) {
      for (std::size_t i = 0; i < agents.size(); ++i) {
        const std::vector<RangeMeasurement> ranges = world.ranges(i, t);
        const UwbStatus status = agents[i].on_ranges(ranges);
        const Pose2& truth = world.body(i).pose;
        result.robots[i].fixes.push_back({t, status, agents[i].last_fix().position, {truth.x, truth.y}});
      }
    }
    // Leaders act before their followers (plan order), and broadcast what they just decided.
    for (std::size_t i = 0; i < agents.size(); ++i) {
      const AgentOutput output = agents[i].step(t);
      world.set_command(i, output.command);
      if (ranging) {
        const LeaderState state = agents[i].broadcast(t);
        for (const std::size_t follower : followers_of[i]) static_cast<void>(agents[follower].on_leader_state(state));
      }
      RobotTrace& trace = result.robots[i];
      const RobotBody& body = world.body(i);
      trace.reference.push_back(reference_at(plan, i, t));
      trace.truth.push_back(body.pose);
      trace.v.push_back(body.v);
      trace.omega.push_back(body.omega);
      trace.wheels.push_back(body.wheels);
      trace.estimate.push_back(agents[i].estimate());
      trace.command.push_back(output.command);
      trace.status.push_back(output.status);
    }
    if (k + 1 < result.times.size()) world.step(t);
    if (progress && k % progress_every == 0) progress(static_cast<double>(k) / static_cast<double>(result.times.size()));
  }
  if (progress) progress(1.0);
  return result;
}

}  // namespace formation
