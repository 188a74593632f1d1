#include "formation/sim/simulator.hpp"

#include <optional>

#include "formation/sim/plan_reference.hpp"

#ifdef FORMATION_HAVE_OPENMP
#include <omp.h>
#endif

namespace formation {

namespace {

// Below this many robots a step is too short to share between threads.
constexpr std::size_t kParallelFrom = 64;

// Calls work(i) for i in [0, count), on `team` threads when `parallel` (a serial loop otherwise: even a
// one-thread parallel region costs a microsecond, as much as a small formation's step).
template <class Work>
void for_each_robot(std::size_t count, bool parallel, [[maybe_unused]] int team, Work work) {
  if (!parallel) {
    for (std::size_t i = 0; i < count; ++i) work(i);
    return;
  }
  const auto size = static_cast<std::ptrdiff_t>(count);
#pragma omp parallel for schedule(static) num_threads(team)
  for (std::ptrdiff_t i = 0; i < size; ++i) work(static_cast<std::size_t>(i));
}

// The robots by depth in the tree of parents, each level in plan order: a level's robots act at the
// same time, after their parents.
std::vector<std::vector<std::size_t>> levels_of(const Plan& plan) {
  std::vector<std::vector<std::size_t>> levels;
  for (std::size_t i = 0; i < plan.robots.size(); ++i) {
    const std::size_t depth = plan.depth_of(i);
    if (levels.size() <= depth) levels.resize(depth + 1);
    levels[depth].push_back(i);
  }
  return levels;
}

}  // namespace

void simulate(const Scenario& scenario, const Plan& plan, RunObserver& observer,
              const std::function<void(double)>& progress, int threads, double max_samples) {
  require_runnable(scenario, plan, max_samples);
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
  const std::vector<std::vector<std::size_t>> levels = levels_of(plan);
  const std::size_t robots = agents.size();
  const bool parallel = robots >= kParallelFrom;
#ifdef FORMATION_HAVE_OPENMP
  const int team = threads > 0 ? threads : omp_get_max_threads();
#else
  const int team = threads;
#endif
  std::vector<RobotSample> steps(agents.size());
  std::vector<FixSample> fixes(agents.size());
  PlanSampler sampler(plan);
  // Each robot's work depends only on its own state and its parent's broadcast, and every robot has its
  // own random generators: the bytes are the same whatever the number of threads.
  for (std::size_t k = 0; k < times.size(); ++k) {
    const double t = times[k];
    const bool ranging = k % period == 0;
    if (k > 0) {
      const double dt = t - times[k - 1];
      for_each_robot(robots, parallel, team, [&](std::size_t i) { agents[i].on_odometry(world.odometry(i), dt); });
    }
    if (ranging) {
      for_each_robot(robots, parallel, team, [&](std::size_t i) {
        const UwbStatus status = agents[i].on_ranges(world.ranges(i, t));
        const Pose2& truth = world.body(i).pose;
        fixes[i] = {t, status, agents[i].last_fix().position, {truth.x, truth.y}};
      });
      for (std::size_t i = 0; i < robots; ++i) observer.on_fix(i, fixes[i]);
    }
    const std::vector<ReferenceState>& planned = sampler.at(t);
    // Parents act before their children, and broadcast what they just decided.
    for (const std::vector<std::size_t>& level : levels) {
      for_each_robot(level.size(), parallel && level.size() >= kParallelFrom, team, [&](std::size_t j) {
        const std::size_t i = level[j];
        const AgentOutput output = agents[i].act(t);
        world.set_command(i, output.command);
        if (ranging && !children[i].empty()) {
          const FrameBroadcast state = agents[i].broadcast(t);
          for (const std::size_t child : children[i]) static_cast<void>(agents[child].on_parent_state(state));
        }
        const RobotBody& body = world.body(i);
        steps[i] = {planned[i], body.pose, body.v, body.omega, body.wheels, agents[i].estimate(), output.command, output.status};
      });
    }
    observer.on_step(k, t, steps);
    if (k + 1 < times.size()) {
      for_each_robot(robots, parallel, team, [&](std::size_t i) { world.advance_robot(i); });
      world.apply_faults(t);
    }
    if (progress && k % progress_every == 0) progress(static_cast<double>(k) / static_cast<double>(times.size()));
  }
  if (progress) progress(1.0);
}

SimResult simulate(const Scenario& scenario, const Plan& plan, const std::function<void(double)>& progress, int threads,
                   double max_samples) {
  std::vector<std::string> names;
  for (const RobotPlan& robot : plan.robots) names.push_back(robot.name);
  TraceRecorder recorder(names);
  simulate(scenario, plan, recorder, progress, threads, max_samples);
  return std::move(recorder.result());
}

}  // namespace formation
