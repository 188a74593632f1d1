#include "formation/sim/simulator.hpp"

#include <optional>

namespace formation {

SimResult simulate(const Scenario& scenario, const Plan& plan, const std::function<void(double)>& progress) {
  require_runnable(scenario, plan);
  const std::vector<Pose2> starts = initial_poses(plan);
  std::vector<std::string> names;
  for (const RobotPlan& robot : plan.robots) names.push_back(robot.name);
  World world(scenario, names, starts);
  const AgentParams agent_params = scenario.agent();
  std::vector<PlanReference> references;
  references.reserve(plan.robots.size());  // the agents hold references to them
  std::vector<RobotAgent> agents;
  std::vector<std::vector<std::size_t>> children(plan.robots.size());
  for (std::size_t i = 0; i < plan.robots.size(); ++i) {
    references.emplace_back(plan, i);
    const std::optional<Eigen::Vector2d> offset = i == 0 ? std::nullopt : std::optional(plan.robots[i].offset);
    agents.emplace_back(agent_params, names[i], references[i], starts[i], offset);
    children[i] = plan.children_of(i);
  }

  SimResult result;
  result.times = sample_times(run_duration(scenario, plan), scenario.sim.dt);
  result.robots.resize(plan.robots.size());
  for (std::size_t i = 0; i < plan.robots.size(); ++i) {
    RobotTrace& trace = result.robots[i];
    trace.name = names[i];
    for (auto* series : {&trace.truth, &trace.estimate}) series->reserve(result.times.size());
  }
  const std::size_t period = ranging_period(scenario);
  const std::size_t progress_every = std::max<std::size_t>(1, result.times.size() / 100);

  for (std::size_t k = 0; k < result.times.size(); ++k) {
    const double t = result.times[k];
    const bool ranging = k % period == 0;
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
    // Parents act before their children (plan order), and broadcast what they just decided.
    for (std::size_t i = 0; i < agents.size(); ++i) {
      const AgentOutput output = agents[i].step(t);
      world.set_command(i, output.command);
      if (ranging) {
        const FrameBroadcast state = agents[i].broadcast(t);
        for (const std::size_t child : children[i]) static_cast<void>(agents[child].on_parent_state(state));
      }
      RobotTrace& trace = result.robots[i];
      const RobotBody& body = world.body(i);
      trace.reference.push_back(references[i].reference(t));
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
