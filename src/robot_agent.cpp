#include "formation/robot_agent.hpp"

#include <algorithm>
#include <cmath>

#include "formation/angles.hpp"
#include "formation/follower.hpp"

namespace formation {

namespace {
// Fixes rejected in a row before the filter is judged lost (a push, a long outage) and re-anchored on
// UWB: half a second at the default 10 Hz.
constexpr int kRejectionsBeforeReset = 5;
}  // namespace

std::string to_string(AgentStatus status) {
  switch (status) {
    case AgentStatus::tracking: return "tracking";
    case AgentStatus::holding: return "holding";
    case AgentStatus::leader_lost: return "leader_lost";
    case AgentStatus::waiting_for_leader: return "waiting_for_leader";
  }
  return "unknown";
}

FrameMotion extrapolate(const LeaderState& state, double t) {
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

bool plausible(const LeaderState& state, double latest_t, double max_speed, double max_omega) {
  const bool finite = std::isfinite(state.t) && std::isfinite(state.pose.x) && std::isfinite(state.pose.y) &&
                      std::isfinite(state.pose.heading) && std::isfinite(state.v) && std::isfinite(state.omega) &&
                      std::isfinite(state.accel) && std::isfinite(state.alpha);
  return finite && state.t >= latest_t && std::abs(state.v) <= max_speed && std::abs(state.omega) <= max_omega;
}

RobotAgent::RobotAgent(const Plan& plan, std::size_t robot, const Pose2& initial_pose)
    : plan_(plan), robot_(robot), offset_(plan.robots.at(robot).offset), ekf_(plan.scenario.ekf) {
  ekf_.initialize({initial_pose.x, initial_pose.y, initial_pose.heading});
  last_reference_ = reference_at(plan, robot, 0.0);
}

void RobotAgent::on_odometry(const WheelSpeeds& measured, double dt) {
  const Eigen::Vector2d body = body_velocity(measured, plan_.scenario.robot.wheel_base);
  static_cast<void>(ekf_.predict(body.x(), body.y(), dt));
}

UwbStatus RobotAgent::on_ranges(std::span<const RangeMeasurement> ranges) {
  const UwbParams& uwb = plan_.scenario.uwb;
  last_fix_ = estimate_position(uwb.anchors, ranges, uwb.tag_height, uwb.range_noise_std);
  if (last_fix_.status != UwbStatus::ok) return last_fix_.status;
  if (ekf_.update_position(last_fix_.position, last_fix_.covariance) == EkfUpdateStatus::rejected_by_gate &&
      ekf_.consecutive_rejections() >= kRejectionsBeforeReset) {
    ekf_.reanchor(last_fix_.position, last_fix_.covariance);
  }
  return last_fix_.status;
}

void RobotAgent::on_open_loop_leader_state(const LeaderState& state) {
  // The paper's eq 22: speed from successive desired positions derived from each broadcast, over a chord
  // of at least control.open_loop_min_chord, since at low speed the steps are smaller than the noise of
  // the leader's estimate (its heading's, times the offset's length). The heading is the chord's, by
  // atan2 (DESIGN items 2–3).
  const Scenario& scenario = plan_.scenario;
  const Eigen::Vector2d desired = follower_position({state.pose.x, state.pose.y}, state.pose.heading, offset_);
  const bool resumed = chord_start_ && state.t - last_leader_time_ > scenario.control.leader_timeout;
  if (!chord_start_ || resumed) {
    // First contact, or the leader is back after the failsafe stopped the robot: start afresh from here.
    if (!chord_start_) open_loop_heading_ = last_reference_.heading;  // the robot's own start heading
    open_loop_target_heading_ = open_loop_heading_;
    chord_start_ = desired;
    chord_start_t_ = state.t;
    open_loop_command_ = {};
    open_loop_chords_ = open_loop_driven_;
    open_loop_partial_chord_ = 0.0;
    return;
  }
  if (!(state.t > chord_start_t_)) return;
  const Eigen::Vector2d chord = desired - *chord_start_;
  const double length = chord.norm();
  if (length >= scenario.control.open_loop_min_chord && length > 1e-9) {
    open_loop_target_heading_ = std::atan2(chord.y(), chord.x());
    // Turned toward at the rate that reaches it by the next broadcast.
    open_loop_command_ = {length / (state.t - chord_start_t_),
                          wrap_angle(open_loop_target_heading_ - open_loop_heading_) * scenario.uwb.rate};
    open_loop_chords_ += length;
    open_loop_partial_chord_ = 0.0;
    chord_start_ = desired;
    chord_start_t_ = state.t;
  } else {
    open_loop_partial_chord_ = length;
  }
}

bool RobotAgent::on_leader_state(const LeaderState& state) {
  // Twice the plan's speeds leaves room for a leader that catches up after a disturbance.
  const double max_speed = 2.0 * plan_.scenario.robot.max_wheel_speed;
  const double max_omega = 4.0 * plan_.scenario.robot.max_wheel_speed / plan_.scenario.robot.wheel_base;
  if (!plausible(state, leader_state_ ? leader_state_->t : -1e300, max_speed, max_omega)) {
    ++dropped_messages_;
    return false;
  }
  if (plan_.scenario.control.mode == ControlMode::open_loop) on_open_loop_leader_state(state);
  leader_state_ = state;
  last_leader_time_ = state.t;
  return true;
}

Pose2 RobotAgent::estimate() const { return {ekf_.pose().x(), ekf_.pose().y(), ekf_.pose().z()}; }

ReferenceState RobotAgent::follower_reference_at(double t) const {
  return follower_reference(t, extrapolate(*leader_state_, t), offset_, plan_.scenario.robot.wheel_base);
}

AgentOutput RobotAgent::step(double t) {
  const Scenario& scenario = plan_.scenario;
  const double dt = std::max(0.0, t - last_step_time_);
  last_step_time_ = t;
  AgentOutput output;
  const bool is_leader = robot_ == 0;
  if (is_leader) {
    output.reference = reference_at(plan_, 0, t);
    output.status = t > plan_.leader.duration() ? AgentStatus::holding : AgentStatus::tracking;
  } else if (!leader_state_) {
    output.reference = last_reference_;
    output.status = AgentStatus::waiting_for_leader;
  } else if (t - last_leader_time_ > scenario.control.leader_timeout) {
    // Failsafe: brake along the current curvature within max_decel, then hold.
    output.status = AgentStatus::leader_lost;
    output.reference = last_reference_;
    const double speed = std::abs(last_command_.v);
    const double slower = std::max(0.0, speed - scenario.control.max_decel * dt);
    const double scale = speed > 0.0 ? slower / speed : 0.0;
    output.command = {last_command_.v * scale, last_command_.omega * scale};
    last_command_ = output.command;
    if (scenario.control.mode == ControlMode::open_loop) advance_open_loop(output.command);
    return output;
  } else {
    output.reference = follower_reference_at(t);
    output.status = AgentStatus::tracking;
  }
  if (output.status == AgentStatus::waiting_for_leader) {
    output.command = {};
  } else if (scenario.control.mode == ControlMode::open_loop) {
    output.command = is_leader ? VelocityCommand{output.reference.v, output.reference.omega} : open_loop_command_;
    if (!is_leader) {
      // Stop turning at the chord's heading rather than overshoot it when the next chord is late, and
      // never drive further than the desired point has been seen to move (a leader that stops completes
      // no more chords).
      const double remaining = wrap_angle(open_loop_target_heading_ - open_loop_heading_);
      if (output.command.omega * remaining <= 0.0 || std::abs(output.command.omega) * scenario.sim.dt > std::abs(remaining)) {
        output.command.omega = remaining / scenario.sim.dt;
      }
      output.command.v = std::min(output.command.v, std::max(0.0, open_loop_chords_ + open_loop_partial_chord_ - open_loop_driven_) / scenario.sim.dt);
    }
  } else {
    // The command acts over the coming step, so feed forward the speed the reference will have at its end.
    ReferenceState ahead = output.reference;
    ahead.v += ahead.accel * scenario.sim.dt;
    output.command = kanayama_control(ahead, estimate(), scenario.control.gains);
  }
  output.command = limit_wheel_speeds(output.command, scenario.robot.wheel_base, scenario.robot.max_wheel_speed);
  if (!is_leader && scenario.control.mode == ControlMode::open_loop) advance_open_loop(output.command);
  last_reference_ = output.reference;
  last_command_ = output.command;
  return output;
}

void RobotAgent::advance_open_loop(const VelocityCommand& command) {
  const double dt = plan_.scenario.sim.dt;
  open_loop_heading_ = wrap_angle(open_loop_heading_ + command.omega * dt);
  open_loop_driven_ += std::abs(command.v) * dt;
}

LeaderState RobotAgent::broadcast(double t) const {
  // α is the planned one: a follower's reference carries no turn-rate rate, and without it its own
  // followers' ω = (ṗ × p̈)/|ṗ|² would miss a term that grows as 1/v when the formation slows to a stop.
  return {t, estimate(), last_reference_.v, last_reference_.omega, last_reference_.accel,
          frame_motion_at(plan_, robot_, t).alpha};
}

}  // namespace formation
