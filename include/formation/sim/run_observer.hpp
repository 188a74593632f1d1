#pragma once
// A run as it happens: the simulator (and the DDS world) hand each step of every robot to observers
// that write rows, accumulate metrics or keep what a report draws, so that a run's memory does not grow
// with its duration. TraceRecorder keeps everything, for tests and for callers that want the traces.

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "formation/control/agent_status.hpp"
#include "formation/core/kinematics.hpp"
#include "formation/localization/uwb.hpp"
#include "formation/planning/trajectory.hpp"

namespace formation {

/// One UWB fix of one robot.
struct FixSample {
  double t{0.0};
  UwbStatus status{UwbStatus::ok};
  Eigen::Vector2d position{Eigen::Vector2d::Zero()};
  Eigen::Vector2d truth{Eigen::Vector2d::Zero()};
};

/// One robot at one simulation time.
struct RobotSample {
  ReferenceState reference;  ///< the plan's exact reference
  Pose2 truth;
  double v{0.0};       ///< true body speed, m/s
  double omega{0.0};   ///< true yaw rate, rad/s
  WheelSpeeds wheels;  ///< true wheel ground speeds, m/s
  Pose2 estimate;
  VelocityCommand command;
  AgentStatus status{AgentStatus::tracking};
  std::optional<Eigen::Vector2d> lookahead;  ///< the pursuit laws' look-ahead point, when one was pursued
  SafetyAction safety{SafetyAction::none};  ///< what the robot's safety filter did to its command
  VelocityCommand safety_change;            ///< the filtered command minus the tracking law's
};

/// Receives a run step by step. Calls come from one thread, in time order: at each time the fixes taken
/// then (robot by robot), then the step of every robot; on_step_part alone may come from other threads.
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  virtual void on_fix(std::size_t robot, const FixSample& fix) = 0;
  /// `robots` is indexed like Plan::robots; k counts the steps from 0.
  virtual void on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) = 0;
  /// The share of on_step(k, t, robots) that may run on several threads, as a number of parts (none unless
  /// overridden). A simulator may ask, from the calling thread, just before on_step; it then calls
  /// on_step_part(p) once for each p in [0, parts), from any thread and at once with each other, and then
  /// on_step(k, t, robots) with the same `robots`, unchanged meanwhile. An observer must give on_step the
  /// same result whether or not its parts ran (replay asks for none).
  virtual std::size_t step_parts(std::size_t k, double t, const std::vector<RobotSample>& robots) {
    static_cast<void>(k);
    static_cast<void>(t);
    static_cast<void>(robots);
    return 0;
  }
  virtual void on_step_part(std::size_t part) { static_cast<void>(part); }
  /// What a robot measured at t, before its fix: its encoders' wheel speeds over the step that ends at t
  /// (none at the first step) and its UWB ranges (empty off the ranging steps): what `formation localize`
  /// replays. Ignored unless overridden.
  virtual void on_measurements(std::size_t robot, double t, const std::optional<WheelSpeeds>& odometry,
                               std::span<const RangeMeasurement> ranges) {
    static_cast<void>(robot);
    static_cast<void>(t);
    static_cast<void>(odometry);
    static_cast<void>(ranges);
  }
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
  std::vector<SafetyAction> safety;
  std::vector<VelocityCommand> safety_change;
  std::vector<std::optional<Eigen::Vector2d>> lookahead;  ///< empty in a trace recorded without it
  std::vector<FixSample> fixes;                           ///< at the UWB rate

  [[nodiscard]] RobotSample sample(std::size_t k) const {
    return {reference[k], truth[k],   v[k],      omega[k],  wheels[k],
            estimate[k],  command[k], status[k], k < lookahead.size() ? lookahead[k] : std::nullopt,
            safety[k],    safety_change[k]};
  }
  /// Appends one step's sample, the inverse of sample().
  void push(const RobotSample& sample);
};

struct SimResult {
  std::vector<double> times;  ///< s, every sim.dt
  std::vector<RobotTrace> robots;
};

/// Keeps every step of every robot: memory grows with robots × duration.
class TraceRecorder final : public RunObserver {
 public:
  explicit TraceRecorder(const std::vector<std::string>& names);
  void on_fix(std::size_t robot, const FixSample& fix) override;
  void on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) override;
  [[nodiscard]] SimResult& result() noexcept { return result_; }

 private:
  SimResult result_;
};

/// Hands a recorded run to `observer` as the simulator would have, step by step.
void replay(const SimResult& result, RunObserver& observer);

/// The step parts of several observers as one numbering: each observer's after the previous one's.
class StepParts {
 public:
  /// Asks each observer for its parts of step k; returns their sum.
  std::size_t ask(const std::vector<RunObserver*>& observers, std::size_t k, double t,
                  const std::vector<RobotSample>& robots);
  /// Part `part` of the numbering made by the last ask, handed to its observer.
  void run(std::size_t part) const;

 private:
  std::vector<std::pair<std::size_t, RunObserver*>> ends_;  // each observer's parts end, and the observer
};

/// Hands every call on to each of several observers, in order.
class ObserverList final : public RunObserver {
 public:
  explicit ObserverList(std::vector<RunObserver*> observers) : observers_(std::move(observers)) {}
  void on_fix(std::size_t robot, const FixSample& fix) override;
  void on_measurements(std::size_t robot, double t, const std::optional<WheelSpeeds>& odometry,
                       std::span<const RangeMeasurement> ranges) override;
  void on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) override;
  std::size_t step_parts(std::size_t k, double t, const std::vector<RobotSample>& robots) override;
  void on_step_part(std::size_t part) override { parts_.run(part); }

 private:
  std::vector<RunObserver*> observers_;
  StepParts parts_;
};

}  // namespace formation
