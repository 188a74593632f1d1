#include "formation/control/frame_broadcast.hpp"

#include <algorithm>
#include <cmath>

#include "formation/core/angles.hpp"

namespace formation {

FrameMotion extrapolate(const FrameBroadcast& state, double t) {
  const double tau = std::max(0.0, t - state.t);
  FrameMotion frame;
  const double v = state.v + state.accel * tau;
  frame.omega = state.omega + state.alpha * tau;
  frame.alpha = state.alpha;
  frame.heading = wrap_angle(state.pose.heading + state.omega * tau + 0.5 * state.alpha * tau * tau);
  // Position along the chord of the arc: at the mean heading of the interval, its length the distance
  // travelled times sin(φ/2)/(φ/2), φ = ω·τ (exact for constant v and ω).
  const double half_turn = 0.5 * state.omega * tau;
  const double chord = sinc(half_turn);
  const double mean_heading = state.pose.heading + half_turn;
  const double distance = (state.v * tau + 0.5 * state.accel * tau * tau) * chord;
  frame.position = Eigen::Vector2d(state.pose.x, state.pose.y) +
                   distance * Eigen::Vector2d(std::cos(mean_heading), std::sin(mean_heading));
  const Eigen::Vector2d tangent(std::cos(frame.heading), std::sin(frame.heading));
  frame.velocity = v * tangent;
  frame.acceleration = state.accel * tangent + v * frame.omega * Eigen::Vector2d(-tangent.y(), tangent.x());
  return frame;
}

GapExtrapolation extrapolate_over_gap(const FrameBroadcast& state, double t, double horizon, double max_accel) {
  GapExtrapolation result;
  if (t - state.t <= horizon) {
    result.frame = extrapolate(state, t);
    return result;
  }
  const FrameMotion edge = extrapolate(state, state.t + horizon);
  FrameBroadcast held;
  held.t = state.t + horizon;
  held.pose = {edge.position.x(), edge.position.y(), edge.heading};
  held.v = state.v + state.accel * horizon;
  held.omega = edge.omega;
  result.frame = extrapolate(held, t);
  result.gap = (t - state.t) - horizon;  // > 0 whenever this branch is taken, unlike t − held.t
  result.uncertainty = 0.5 * max_accel * result.gap * result.gap;
  return result;
}

bool plausible(const FrameBroadcast& state, double latest_t, double max_speed, double max_omega) {
  const bool finite = std::isfinite(state.t) && std::isfinite(state.pose.x) && std::isfinite(state.pose.y) &&
                      std::isfinite(state.pose.heading) && std::isfinite(state.v) && std::isfinite(state.omega) &&
                      std::isfinite(state.accel) && std::isfinite(state.alpha);
  return finite && state.t >= latest_t && std::abs(state.v) <= max_speed && std::abs(state.omega) <= max_omega;
}

}  // namespace formation
