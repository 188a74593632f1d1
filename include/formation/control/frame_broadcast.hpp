#pragma once
// What every robot broadcasts for the robots that follow it (its children in the formation's tree), at the
// UWB rate, and how a receiver checks it and carries it forward to the control step's time.

#include "formation/core/kinematics.hpp"
#include "formation/planning/trajectory.hpp"

namespace formation {

/// A robot's estimated pose and the motion it is commanded to make (its reference's v, ω and their
/// rates). On DDS this is the formation_msgs/LeaderState message of /<robot>/leader_state.
struct FrameBroadcast {
  double t{0.0};  ///< s, plan time of the estimate
  Pose2 pose;     ///< estimated pose
  double v{0.0};
  double omega{0.0};
  double accel{0.0};
  double alpha{0.0};
};

/// The broadcasting robot's frame at time t ≥ state.t, extrapolated with constant acceleration and
/// angular acceleration (the message arrives at the UWB rate; the controllers run at every step).
[[nodiscard]] FrameMotion extrapolate(const FrameBroadcast& state, double t);

/// A broadcast's fields are finite, its speeds within `max_speed`/`max_omega`, and it is not older than
/// `latest_t` (a time in the past is stale): the check every receiver makes before acting on it.
[[nodiscard]] bool plausible(const FrameBroadcast& state, double latest_t, double max_speed, double max_omega);

}  // namespace formation
