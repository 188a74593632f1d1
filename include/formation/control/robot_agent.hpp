#pragma once
// The software on one robot: its pose estimate (UWB fixes fused with odometry, paper section 2.2) and
// its tracking controller. It sees only what a real robot sees: its wheel encoders, its UWB ranges and
// the state its parent broadcasts. The single-process simulator and the DDS nodes both run it.

#include <cstddef>
#include <optional>
#include <span>
#include <string>

#include <Eigen/Core>

#include "formation/control/agent_params.hpp"
#include "formation/control/agent_status.hpp"
#include "formation/control/frame_broadcast.hpp"
#include "formation/control/open_loop_follower.hpp"
#include "formation/control/reference_source.hpp"
#include "formation/localization/pose_ekf.hpp"
#include "formation/localization/uwb.hpp"

namespace formation {

struct AgentOutput {
  VelocityCommand command;
  ReferenceState reference;  ///< what the robot tracks now (its on-line reference)
  AgentStatus status{AgentStatus::tracking};
};

class RobotAgent {
 public:
  /// The formation's leader when `parent_offset` is empty: it tracks `reference`. A follower builds its
  /// reference from its parent's broadcasts and its place `parent_offset` (m) in the parent's frame, and
  /// reads `reference` for its start and for the turn-rate rate it broadcasts. `reference` must outlive
  /// the agent. `initial_pose` is where the robot is placed (and knows it is).
  RobotAgent(const AgentParams& params, std::string name, const ReferenceSource& reference,
             const Pose2& initial_pose, std::optional<Eigen::Vector2d> parent_offset = std::nullopt);
  RobotAgent(const AgentParams&, std::string, ReferenceSource&&, const Pose2&,
             std::optional<Eigen::Vector2d> = std::nullopt) = delete;  // the reference would dangle

  /// Wheel encoders: predicts the pose estimate over dt.
  void on_odometry(const WheelSpeeds& measured, double dt);
  /// UWB ranges: a fix, fused into the estimate when it is usable. Returns the fix's status.
  UwbStatus on_ranges(std::span<const RangeMeasurement> ranges);
  /// A broadcast from this robot's parent. Returns false (and ignores it) when it is implausible.
  bool on_parent_state(const FrameBroadcast& state);

  /// What the robot does at time t: its command, the reference it tracks and its status. Never throws.
  [[nodiscard]] AgentOutput act(double t);

  /// This robot's broadcast for its own followers.
  [[nodiscard]] FrameBroadcast broadcast(double t) const;

  [[nodiscard]] Pose2 estimate() const;
  /// The estimate's covariance over (x, y, θ): m², m·rad, rad².
  [[nodiscard]] const Eigen::Matrix3d& estimate_covariance() const noexcept { return ekf_.covariance(); }
  [[nodiscard]] const UwbFix& last_fix() const noexcept { return last_fix_; }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  [[nodiscard]] std::size_t dropped_messages() const noexcept { return dropped_messages_; }

 private:
  [[nodiscard]] bool is_follower() const noexcept { return parent_offset_.has_value(); }
  /// The failsafe of a follower whose parent went silent: brake along the current curvature, then hold.
  [[nodiscard]] AgentOutput brake(double elapsed);
  /// The control law's command for `reference`: open loop (the paper) or Kanayama's feedback.
  [[nodiscard]] VelocityCommand control_command(const ReferenceState& reference) const;

  AgentParams params_;
  std::string name_;
  const ReferenceSource& reference_;
  std::optional<Eigen::Vector2d> parent_offset_;
  std::optional<OpenLoopFollower> open_loop_;  ///< a follower in open_loop mode
  PoseEkf ekf_;
  UwbFix last_fix_;
  std::optional<FrameBroadcast> parent_state_;
  double last_parent_time_{0.0};
  ReferenceState last_reference_;
  VelocityCommand last_command_;
  double last_step_time_{0.0};
  std::size_t dropped_messages_{0};
};

}  // namespace formation
