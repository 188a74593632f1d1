#pragma once
// The software on one robot: its pose estimate (UWB fixes fused with odometry, paper section 2.2) and
// its tracking controller. It sees only what a real robot sees: its wheel encoders, its UWB ranges and
// the state its leader broadcasts. The single-process simulator and the DDS nodes both run it.

#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "formation/plan.hpp"
#include "formation/pose_ekf.hpp"
#include "formation/tracking.hpp"
#include "formation/uwb.hpp"

namespace formation {

/// What a robot broadcasts for the robots that follow it, at the UWB rate: its estimated pose and the
/// motion it is commanded to make (its reference's v, ω and their rates).
struct LeaderState {
  double t{0.0};  ///< s, plan time of the estimate
  Pose2 pose;     ///< estimated pose
  double v{0.0};
  double omega{0.0};
  double accel{0.0};
  double alpha{0.0};
};

/// The leader's frame at time t ≥ state.t, extrapolated with constant acceleration and angular
/// acceleration (the message arrives at the UWB rate; the controllers run at every step).
[[nodiscard]] FrameMotion extrapolate(const LeaderState& state, double t);

/// A LeaderState's fields are finite, its speeds within `max_speed`/`max_omega`, and it is not older
/// than `latest_t` (a time in the past is stale): the check every receiver makes before acting on it.
[[nodiscard]] bool plausible(const LeaderState& state, double latest_t, double max_speed, double max_omega);

enum class AgentStatus {
  tracking,            ///< following a fresh reference
  holding,             ///< the plan is over: at rest at the goal
  leader_lost,         ///< no leader state for longer than the timeout: braking to a stop, then holding
  waiting_for_leader,  ///< no leader state received yet
};

[[nodiscard]] std::string to_string(AgentStatus status);

struct AgentOutput {
  VelocityCommand command;
  ReferenceState reference;  ///< what the robot tracks now (its on-line reference)
  AgentStatus status{AgentStatus::tracking};
};

class RobotAgent {
 public:
  /// `robot` indexes plan.robots. The leader tracks the plan; a follower builds its reference from its
  /// leader's broadcasts. `initial_pose` is where the robot is placed (and knows it is).
  RobotAgent(const Plan& plan, std::size_t robot, const Pose2& initial_pose);

  /// Wheel encoders: predicts the pose estimate over dt.
  void on_odometry(const WheelSpeeds& measured, double dt);
  /// UWB ranges: a fix, fused into the estimate when it is usable. Returns the fix's status.
  UwbStatus on_ranges(std::span<const RangeMeasurement> ranges);
  /// A broadcast from this robot's leader. Returns false (and ignores it) when it is implausible.
  bool on_leader_state(const LeaderState& state);

  /// The command for the current time. Never throws.
  [[nodiscard]] AgentOutput step(double t);

  /// This robot's broadcast for its own followers.
  [[nodiscard]] LeaderState broadcast(double t) const;

  [[nodiscard]] Pose2 estimate() const;
  /// The estimate's covariance over (x, y, θ): m², m·rad, rad².
  [[nodiscard]] const Eigen::Matrix3d& estimate_covariance() const noexcept { return ekf_.covariance(); }
  [[nodiscard]] const UwbFix& last_fix() const noexcept { return last_fix_; }
  [[nodiscard]] const std::string& name() const noexcept { return plan_.robots[robot_].name; }
  [[nodiscard]] std::size_t dropped_messages() const noexcept { return dropped_messages_; }

 private:
  [[nodiscard]] ReferenceState follower_reference_at(double t) const;
  void on_open_loop_leader_state(const LeaderState& state);
  /// Advances the heading and distance an open-loop follower's own commands have turned and driven it
  /// by one step of `command`.
  void advance_open_loop(const VelocityCommand& command);

  const Plan& plan_;
  std::size_t robot_;
  Eigen::Vector2d offset_;
  PoseEkf ekf_;
  UwbFix last_fix_;
  std::optional<LeaderState> leader_state_;
  double last_leader_time_{0.0};
  ReferenceState last_reference_;
  VelocityCommand last_command_;
  double last_step_time_{0.0};
  std::size_t dropped_messages_{0};
  // Open-loop (paper) followers: where the next chord starts (the end of the last one) and when; the last
  // chord's heading and the command from it; the length of the chords completed and of the one under
  // way (together, how far the desired point has been seen to move); and the heading and distance the
  // robot's own commands have turned and driven it.
  std::optional<Eigen::Vector2d> chord_start_;
  double chord_start_t_{0.0};
  double open_loop_target_heading_{0.0};
  VelocityCommand open_loop_command_;
  double open_loop_chords_{0.0};
  double open_loop_partial_chord_{0.0};
  double open_loop_heading_{0.0};
  double open_loop_driven_{0.0};
};

}  // namespace formation
