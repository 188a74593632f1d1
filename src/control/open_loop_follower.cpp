#include "formation/control/open_loop_follower.hpp"

#include <algorithm>
#include <cmath>

#include "formation/core/angles.hpp"
#include "formation/planning/follower.hpp"

namespace formation {

OpenLoopFollower::OpenLoopFollower(const Eigen::Vector2d& offset, double min_chord, double turn_rate)
    : offset_(offset), min_chord_(min_chord), turn_rate_(turn_rate) {}

void OpenLoopFollower::on_parent_state(const FrameBroadcast& state, bool after_gap, double start_heading) {
  // Eq 22: speed from successive desired positions, over a chord of at least min_chord, since at low speed
  // the steps are smaller than the noise of the parent's estimate (its heading's, times the offset's
  // length). The heading is the chord's, by atan2 (docs/design.md, defects 2 and 3).
  const Eigen::Vector2d desired = follower_position({state.pose.x, state.pose.y}, state.pose.heading, offset_);
  if (!chord_start_ || after_gap) {
    // First contact, or the parent is back after the failsafe stopped the robot: start afresh from here.
    if (!chord_start_) heading_ = start_heading;
    target_heading_ = heading_;
    chord_start_ = desired;
    chord_start_t_ = state.t;
    chord_command_ = {};
    chords_ = driven_;
    partial_chord_ = 0.0;
    return;
  }
  if (!(state.t > chord_start_t_)) return;
  const Eigen::Vector2d chord = desired - *chord_start_;
  const double length = chord.norm();
  if (length >= min_chord_ && length > 1e-9) {
    target_heading_ = std::atan2(chord.y(), chord.x());
    // Turned toward at the rate that reaches it within 1/turn_rate.
    chord_command_ = {length / (state.t - chord_start_t_), wrap_angle(target_heading_ - heading_) * turn_rate_};
    chords_ += length;
    partial_chord_ = 0.0;
    chord_start_ = desired;
    chord_start_t_ = state.t;
  } else {
    partial_chord_ = length;
  }
}

VelocityCommand OpenLoopFollower::command(double dt) const {
  VelocityCommand command = chord_command_;
  // Stop turning at the chord's heading rather than overshoot it when the next chord is late, and never
  // drive further than the desired point has been seen to move (a parent that stops completes no chords).
  const double remaining = wrap_angle(target_heading_ - heading_);
  if (command.omega * remaining <= 0.0 || std::abs(command.omega) * dt > std::abs(remaining)) {
    command.omega = remaining / dt;
  }
  command.v = std::min(command.v, std::max(0.0, chords_ + partial_chord_ - driven_) / dt);
  return command;
}

void OpenLoopFollower::advance(const VelocityCommand& command, double dt) {
  heading_ = wrap_angle(heading_ + command.omega * dt);
  driven_ += std::abs(command.v) * dt;
}

}  // namespace formation
