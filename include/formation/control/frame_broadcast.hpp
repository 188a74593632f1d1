#pragma once
// What every robot broadcasts for the robots that follow it (its children in the formation's tree), at
// control.broadcast_rate, and how a receiver checks it and carries it forward to the control step's time.

#include "formation/core/kinematics.hpp"
#include "formation/planning/trajectory.hpp"

namespace formation {

/// The frame a robot's children follow (the leader's estimated pose, a tracking follower's reference pose:
/// RobotAgent::broadcast) and the motion it is commanded to make (its reference's v, ω and their rates).
/// On DDS this is the formation_msgs/LeaderState message of /<robot>/leader_state.
struct FrameBroadcast {
  double t{0.0};  ///< s, plan time of the pose
  Pose2 pose;     ///< the frame's pose
  double v{0.0};
  double omega{0.0};
  double accel{0.0};
  double alpha{0.0};
};

/// The broadcasting robot's frame at time t ≥ state.t, extrapolated with constant acceleration and
/// angular acceleration (the message may arrive less often than every step, or late; the controllers run
/// at every step).
[[nodiscard]] FrameMotion extrapolate(const FrameBroadcast& state, double t);

/// A parent's state carried forward to time t, over a gap in its broadcasts when t is more than
/// `horizon` after it.
struct GapExtrapolation {
  FrameMotion frame;
  Eigen::Vector2d tangent{1.0, 0.0};  ///< (cos, sin) of frame.heading, made once for every follower of the frame
  double gap{0.0};          ///< s by which t is beyond the horizon (0: no gap)
  double uncertainty{0.0};  ///< m: ½·max_accel·gap², how far a parent that changed its speed by up to
                            ///< max_accel at the horizon would be from frame.position
};

/// Up to `horizon` after the state (its broadcasts' period, with room for one late), extrapolate();
/// beyond it, the motion at the horizon held: its speed and turn rate constant, along their arc (closed
/// form), so that a gap does not run the state's accelerations on without bound. Continuous at the
/// horizon; equal to extrapolate() before it.
[[nodiscard]] GapExtrapolation extrapolate_over_gap(const FrameBroadcast& state, double t, double horizon,
                                                    double max_accel);

/// A broadcast's fields are finite, its speeds within `max_speed`/`max_omega`, and it is not older than
/// `latest_t` (a time in the past is stale): the check every receiver makes before acting on it.
[[nodiscard]] bool plausible(const FrameBroadcast& state, double latest_t, double max_speed, double max_omega);

}  // namespace formation
