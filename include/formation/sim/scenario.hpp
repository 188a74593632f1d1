#pragma once
// A scenario is a value: every parameter of a plan and a run, each with its default and unit; the
// scenario file's simulation part (what a run writes, the file's output keys, is io's: io::ScenarioFile).
// Each layer takes only its own part (planning(), agent(), wheel_driver()), so that nothing below the
// simulator knows the file. The defaults reproduce the paper's setting (docs/design.md, defect 8).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "formation/control/agent_params.hpp"
#include "formation/core/parameters.hpp"
#include "formation/drive/wheel_driver.hpp"
#include "formation/drive/wheel_pid.hpp"
#include "formation/localization/pose_ekf.hpp"
#include "formation/localization/uwb.hpp"
#include "formation/planning/plan.hpp"
#include "formation/planning/planning_params.hpp"

namespace formation {

struct SimParams {
  double dt{0.01};                 ///< s, the sampling and control step
  std::optional<double> duration;  ///< s; default: the plan's duration plus settle_time
  double settle_time{15.0};        ///< s simulated after the plan ends, when duration is not set
  std::uint64_t seed{1};           ///< seeds every random generator of a run
  double odometry_noise{0.01};     ///< m/s, standard deviation of each wheel encoder's speed (control.odometry_noise)

  /// dt, duration, settle_time, seed; odometry_noise in the file's control section.
  static const std::vector<Key<SimParams>>& keys();
  void validate(const std::string& prefix = "sim") const;
};

/// A robot displaced by `displacement` (m, world frame) at `time` (s).
struct PushFault {
  std::string robot;
  double time{0.0};
  Eigen::Vector2d displacement{Eigen::Vector2d::Zero()};
};

/// Robot `robot`'s radio stops sending at `time`: from then on its followers hear no state from it and its
/// neighbours' safety filters no broadcast; it still drives, measures and hears.
struct SilenceFault {
  std::string robot;
  double time{0.0};
};

/// Anchor `anchor` (index into uwb.anchors) stops answering at `time`.
struct AnchorFailure {
  std::size_t anchor{0};
  double time{0.0};
};

/// From `start` to `end` (s) each range is an outlier with `probability`.
struct OutlierBurst {
  double start{0.0};
  double end{0.0};
  double probability{0.0};
};

/// The most faults of each kind a scenario may list.
inline constexpr std::size_t kMaxFaults = 1000;

struct FaultParams {
  std::vector<PushFault> pushes;
  std::vector<AnchorFailure> anchor_failures;
  std::vector<OutlierBurst> outliers;
  std::vector<SilenceFault> silences;
  double recovery_tolerance{0.05};  ///< m: recovered once the error is back within this for recovery_hold
  double recovery_hold{1.0};        ///< s

  static const std::vector<Key<FaultParams>>& keys();
  void validate(const std::string& prefix = "faults") const;
};

struct Scenario {
  LeaderParams leader;
  RobotParams robot;
  FormationParams formation;
  SimParams sim;
  UwbParams uwb;
  MotorConfig motor;
  WheelPidGains pid;
  WheelControlMode wheels{WheelControlMode::pid};  ///< the file's control.wheels
  ControlParams control;
  EkfParams ekf;
  FaultParams faults;
  ObstacleParams obstacles;  ///< the file's top-level obstacles and arena
  SafetyParams safety;

  /// Every key of a scenario file but the output keys (io::ScenarioFile::keys() adds them), in the file's
  /// order: each part's keys under its section (docs/design.md, "Scenario keys: declared once").
  static const std::vector<Key<Scenario>>& keys();

  /// Validates every part; throws ParameterError naming the key.
  void validate() const;

  /// What the planner takes: the leader, the robots' limits, the formation, sampled every sim.dt, within
  /// the work budget `max_samples` (not scenario data: the command's --max-samples).
  [[nodiscard]] PlanningParams planning(double max_samples = kDefaultMaxSamples) const {
    return {leader, robot, formation, sim.dt, max_samples, obstacles};
  }
  /// What each robot's agent takes.
  [[nodiscard]] AgentParams agent() const {
    return {
        control,
        robot.wheel_base,
        robot.max_wheel_speed,
        sim.dt,
        uwb,
        ekf,
        safety,
        robot.radius,
        obstacles.empty() ? nullptr : std::make_shared<const ObstacleField>(obstacles.obstacles, obstacles.arena())};
  }
  /// What each robot's wheel drivers take.
  [[nodiscard]] WheelDriverParams wheel_driver() const { return {motor.nominal, motor.body_mass, pid, wheels}; }
};

/// Validates the whole scenario, every key as a file's, then plans its planning(max_samples) part. A
/// refusal names the file's key (sim.dt for the plan's step).
[[nodiscard]] Plan plan_scenario(const Scenario& scenario, const PlanProgress& progress = {},
                                 double max_samples = kDefaultMaxSamples);

/// What a run of `plan` must satisfy before it starts: its steps for every robot within the work budget
/// `max_samples` (robot-samples), and every fault inside the run. Throws ParameterError naming the key.
void require_runnable(const Scenario& scenario, const Plan& plan, double max_samples = kDefaultMaxSamples);

/// Where each robot starts: at its plan reference at t = 0.
[[nodiscard]] std::vector<Pose2> initial_poses(const Plan& plan);

/// The run's end time: sim.duration, or the plan's duration plus sim.settle_time, a whole number of steps.
[[nodiscard]] double run_duration(const Scenario& scenario, const Plan& plan);

/// run_duration before planning: with the plan's duration before time scaling (unscaled_duration), which
/// time scaling only lengthens; for the limits checked before any work.
[[nodiscard]] double run_duration_before_planning(const Scenario& scenario);

/// The UWB rate as a whole number of control steps, so that ranging times do not drift.
[[nodiscard]] std::size_t ranging_period(const Scenario& scenario);

/// control.broadcast_rate as a whole number of control steps (broadcast_period of the rate and sim.dt).
[[nodiscard]] std::size_t broadcast_period(const Scenario& scenario);

}  // namespace formation
