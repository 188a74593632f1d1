#include "formation/sim/simulator.hpp"

#include <optional>

namespace formation {

void simulate(const Scenario& scenario, const Plan& plan, RunObserver& observer,
              const std::function<void(double)>& progress) {
  require_runnable(scenario, plan);
  const std::vector<Pose2> starts = initial_poses(plan);
  std::vector<std::string> names;
  for (const RobotPlan& robot : plan.robots) names.push_back(robot.name);
  World world(scenario, names, starts);
  const AgentParams agent_params = scenario.agent();
  std::vector<PlanReference> references;
  references.reserve(plan.robots.size());  // the agents hold references to them
  std::vector<RobotAgent> agents;
  agents.reserve(plan.robots.size());
  std::vector<std::vector<std::size_t>> children(plan.robots.size());
  for (std::size_t i = 0; i < plan.robots.size(); ++i) {
    references.emplace_back(plan, i);
    const std::optional<Eigen::Vector2d> offset = i == 0 ? std::nullopt : std::optional(plan.robots[i].offset);
    agents.emplace_back(agent_params, names[i], references[i], starts[i], offset);
    if (const std::optional<std::size_t> parent = plan.parent_of(i)) children[*parent].push_back(i);
  }

  const TimeGrid times(run_duration(scenario, plan), scenario.sim.dt);
  const std::size_t period = ranging_period(scenario);
  const std::size_t progress_every = std::max<std::size_t>(1, times.size() / 100);
  std::vector<RobotStep> steps(agents.size());
  PlanSampler sampler(plan);
  for (std::size_t k = 0; k < times.size(); ++k) {
    const double t = times[k];
    const bool ranging = k % period == 0;
    if (k > 0) {
      for (std::size_t i = 0; i < agents.size(); ++i) agents[i].on_odometry(world.odometry(i), t - times[k - 1]);
    }
    if (ranging) {
      for (std::size_t i = 0; i < agents.size(); ++i) {
        const std::vector<RangeMeasurement> ranges = world.ranges(i, t);
        const UwbStatus status = agents[i].on_ranges(ranges);
        const Pose2& truth = world.body(i).pose;
        observer.on_fix(i, {t, status, agents[i].last_fix().position, {truth.x, truth.y}});
      }
    }
    const std::vector<ReferenceState>& planned = sampler.at(t);
    // Parents act before their children (plan order), and broadcast what they just decided.
    for (std::size_t i = 0; i < agents.size(); ++i) {
      const AgentOutput output = agents[i].step(t);
      world.set_command(i, output.command);
      if (ranging) {
        const FrameBroadcast state = agents[i].broadcast(t);
        for (const std::size_t child : children[i]) static_cast<void>(agents[child].on_parent_state(state));
      }
      const RobotBody& body = world.body(i);
      steps[i] = {planned[i], body.pose, body.v, body.omega, body.wheels, agents[i].estimate(), output.command, output.status};
    }
    observer.on_step(k, t, steps);
    if (k + 1 < times.size()) world.step(t);
    if (progress && k % progress_every == 0) progress(static_cast<double>(k) / static_cast<double>(times.size()));
  }
  if (progress) progress(1.0);
}

SimResult simulate(const Scenario& scenario, const Plan& plan, const std::function<void(double)>& progress) {
  std::vector<std::string> names;
  for (const RobotPlan& robot : plan.robots) names.push_back(robot.name);
  TraceRecorder recorder(names);
  simulate(scenario, plan, recorder, progress);
  return std::move(recorder.result());
}

}  // namespace formation
