#pragma once
// The paper's follower (section 2.6, eq 22–25): no feedback on its own pose. From each broadcast of its
// parent it derives its desired position (eq 15–21), and drives at the speed and turns toward the heading
// of the chord between successive desired positions.

#include <optional>

#include <Eigen/Core>

#include "formation/control/frame_broadcast.hpp"
#include "formation/core/kinematics.hpp"

namespace formation {

class OpenLoopFollower {
 public:
  /// `offset` is the follower's place in its parent's frame (m); chords shorter than `min_chord` (m) are
  /// not differentiated; a chord's heading is turned to within 1/`turn_rate` s (`turn_rate` in Hz).
  OpenLoopFollower(const Eigen::Vector2d& offset, double min_chord, double turn_rate);

  /// A plausible broadcast of the parent. `after_gap` says the parent was silent for longer than the
  /// failsafe's timeout (the robot stopped); `start_heading` is the robot's heading before its first one.
  void on_parent_state(const FrameBroadcast& state, bool after_gap, double start_heading);

  /// The command for a control step of `dt`: the last chord's, turning no further than its heading and
  /// driving no further than the desired point has been seen to move.
  [[nodiscard]] VelocityCommand command(double dt) const;

  /// Advances the heading and distance the robot's own commands have turned and driven it by `dt`.
  void advance(const VelocityCommand& command, double dt);

 private:
  Eigen::Vector2d offset_;
  double min_chord_;
  double turn_rate_;
  // Where the next chord starts (the end of the last one) and when; the last chord's heading and the
  // command from it; the length of the chords completed and of the one under way (together, how far the
  // desired point has been seen to move); and the heading and distance the commands have turned and driven.
  std::optional<Eigen::Vector2d> chord_start_;
  double chord_start_t_{0.0};
  double target_heading_{0.0};
  VelocityCommand chord_command_;
  double chords_{0.0};
  double partial_chord_{0.0};
  double heading_{0.0};
  double driven_{0.0};
};

}  // namespace formation
