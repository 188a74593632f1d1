#pragma once
// The single-process closed loop (paper sections 2.2, 2.4, 3.2–3.4): the world's bodies, motors and
// UWB, and one RobotAgent per robot, each broadcasting its state to its children at the UWB rate.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "formation/control/robot_agent.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/world.hpp"

namespace formation {

/// One UWB fix of one robot.
struct FixSample {
  double t{0.0};
  UwbStatus status{UwbStatus::ok};
  Eigen::Vector2d position{Eigen::Vector2d::Zero()};
  Eigen::Vector2d truth{Eigen::Vector2d::Zero()};
};

/// Everything recorded about one robot, one entry per simulation time.
struct RobotTrace {
  std::string name;
  std::vector<ReferenceState> reference;  ///< the plan's exact reference
  std::vector<Pose2> truth;
  std::vector<double> v;
  std::vector<double> omega;
  std::vector<WheelSpeeds> wheels;
  std::vector<Pose2> estimate;
  std::vector<VelocityCommand> command;
  std::vector<AgentStatus> status;
  std::vector<FixSample> fixes;  ///< at the UWB rate
};

struct SimResult {
  std::vector<double> times;  ///< s, every sim.dt
  std::vector<RobotTrace> robots;
};

/// Runs `scenario` along `plan` (its make_plan(scenario.planning())). `progress` (optional) is called with
/// the fraction done, about 100 times. Throws ParameterError, before any work, for a run that is not
/// require_runnable.
[[nodiscard]] SimResult simulate(const Scenario& scenario, const Plan& plan,
                                 const std::function<void(double)>& progress = {});

}  // namespace formation
