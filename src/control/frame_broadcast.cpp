#include "formation/control/frame_broadcast.hpp"

#include <algorithm>
#include <cmath>

#include "formation/core/angles.hpp"
#include "formation/core/same_bits.hpp"

namespace formation {

namespace {
// extrapolate() and the unit tangent of its heading. A straight frame's mean heading is its heading, to the
// bit: then one (cos, sin) serves both.
FrameMotion extrapolate(const FrameBroadcast& state, double t, Eigen::Vector2d& tangent) {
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
  tangent = {std::cos(frame.heading), std::sin(frame.heading)};
  const Eigen::Vector2d along =
      same_bits(mean_heading, frame.heading) ? tangent : Eigen::Vector2d(std::cos(mean_heading), std::sin(mean_heading));
  frame.position = Eigen::Vector2d(state.pose.x, state.pose.y) + distance * along;
  frame.velocity = v * tangent;
  frame.acceleration = state.accel * tangent + v * frame.omega * Eigen::Vector2d(-tangent.y(), tangent.x());
  return frame;
}
}  // namespace

FrameMotion extrapolate(const FrameBroadcast& state, double t) {
  Eigen::Vector2d tangent;
  return extrapolate(state, t, tangent);
}

GapExtrapolation extrapolate_over_gap(const FrameBroadcast& state, double t, double horizon, double max_accel) {
  GapExtrapolation result;
  if (t - state.t <= horizon) {
    result.frame = extrapolate(state, t, result.tangent);
    return result;
  }
  const FrameMotion edge = extrapolate(state, state.t + horizon);
  FrameBroadcast held;
  held.t = state.t + horizon;
  held.pose = {edge.position.x(), edge.position.y(), edge.heading};
  held.v = state.v + state.accel * horizon;
  held.omega = edge.omega;
  result.frame = extrapolate(held, t, result.tangent);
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
