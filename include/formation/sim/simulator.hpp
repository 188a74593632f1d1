#pragma once
// The single-process closed loop (paper sections 2.2, 2.4, 3.2–3.4): the world's bodies, motors and
// UWB, and one RobotAgent per robot, each broadcasting its state to its children (control.broadcast_rate).

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "formation/control/robot_agent.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/run_observer.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/world.hpp"

namespace formation {

/// Runs `scenario` along `plan` (its make_plan(scenario.planning())), handing every step to `observer` as
/// it happens: memory grows with the robots, not with the duration. `progress` (optional) is called with
/// the fraction done, about 100 times. From 64 robots on, the robots are stepped on `threads` threads
/// (0: every core; at most the number of processors), with the same results whatever their number. Throws ParameterError, before any work,
/// for a run that is not require_runnable within the work budget `max_samples`.
void simulate(const Scenario& scenario, const Plan& plan, RunObserver& observer,
              const std::function<void(double)>& progress = {}, int threads = 0,
              double max_samples = kDefaultMaxSamples);

/// The same run, every step of every robot kept (a TraceRecorder): for tests and small runs.
[[nodiscard]] SimResult simulate(const Scenario& scenario, const Plan& plan,
                                 const std::function<void(double)>& progress = {}, int threads = 0,
                                 double max_samples = kDefaultMaxSamples);

}  // namespace formation
