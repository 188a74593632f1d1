#include "formation/control/robot_agent.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "formation/core/angles.hpp"
#include "formation/planning/follower.hpp"

namespace formation {

namespace {
// Fixes rejected in a row before the filter is judged lost (a push, a long outage) and re-anchored on
// UWB: half a second at the default 10 Hz.
constexpr int kRejectionsBeforeReset = 5;
}  // namespace

RobotAgent::RobotAgent(const AgentParams& params, std::string name, const ReferenceSource& reference,
                       const Pose2& initial_pose, std::optional<Eigen::Vector2d> parent_offset)
    : params_(params),
      name_(std::move(name)),
      reference_(reference),
      parent_offset_(parent_offset),
      ekf_(params.ekf),
      last_reference_(reference.reference(0.0)) {
  if (parent_offset_ && params_.control.mode == ControlMode::open_loop) {
    open_loop_.emplace(*parent_offset_, params_.control.open_loop_min_chord, params_.uwb.rate);
  }
  ekf_.initialize({initial_pose.x, initial_pose.y, initial_pose.heading});
}

void RobotAgent::on_odometry(const WheelSpeeds& measured, double dt) {
  const Eigen::Vector2d body = body_velocity(measured, params_.wheel_base);
  static_cast<void>(ekf_.predict(body.x(), body.y(), dt));
}

UwbStatus RobotAgent::on_ranges(std::span<const RangeMeasurement> ranges) {
  last_fix_ = uwb_fix(params_.uwb, ranges);
  if (last_fix_.status != UwbStatus::ok) return last_fix_.status;
  if (ekf_.update_position(last_fix_.position, last_fix_.covariance) == EkfUpdateStatus::rejected_by_gate &&
      ekf_.consecutive_rejections() >= kRejectionsBeforeReset) {
    ekf_.reanchor(last_fix_.position, last_fix_.covariance);
  }
  return last_fix_.status;
}

bool RobotAgent::on_parent_state(const FrameBroadcast& state) {
  // Twice the plan's speeds leaves room for a parent that catches up after a disturbance.
  const double max_speed = 2.0 * params_.max_wheel_speed;
  const double max_omega = 4.0 * params_.max_wheel_speed / params_.wheel_base;
  if (!plausible(state, parent_state_ ? parent_state_->t : -1e300, max_speed, max_omega)) {
    ++dropped_messages_;
    return false;
  }
  if (open_loop_) {
    open_loop_->on_parent_state(state, state.t - last_parent_time_ > params_.control.parent_timeout,
                                last_reference_.heading);
  }
  parent_state_ = state;
  last_parent_time_ = state.t;
  return true;
}

Pose2 RobotAgent::estimate() const { return {ekf_.pose().x(), ekf_.pose().y(), ekf_.pose().z()}; }

AgentOutput RobotAgent::brake(double elapsed) {
  AgentOutput output;
  output.status = AgentStatus::parent_lost;
  output.reference = last_reference_;
  const double speed = std::abs(last_command_.v);
  const double slower = std::max(0.0, speed - params_.control.max_decel * elapsed);
  const double scale = speed > 0.0 ? slower / speed : 0.0;
  output.command = {last_command_.v * scale, last_command_.omega * scale};
  last_command_ = output.command;
  if (open_loop_) open_loop_->advance(output.command, params_.dt);
  return output;
}

VelocityCommand RobotAgent::control_command(const ReferenceState& reference) const {
  if (params_.control.mode == ControlMode::open_loop) {
    return open_loop_ ? open_loop_->command(params_.dt) : VelocityCommand{reference.v, reference.omega};
  }
  // The command acts over the coming step, so feed forward the speed the reference will have at its end.
  ReferenceState ahead = reference;
  ahead.v += ahead.accel * params_.dt;
  return kanayama_control(ahead, estimate(), params_.control.gains);
}

AgentOutput RobotAgent::act(double t) {
  const double elapsed = std::max(0.0, t - last_step_time_);
  last_step_time_ = t;
  if (is_follower() && parent_state_ && t - last_parent_time_ > params_.control.parent_timeout) return brake(elapsed);
  AgentOutput output;
  if (!is_follower()) {
    output.reference = reference_.reference(t);
    output.status = t > reference_.duration() ? AgentStatus::holding : AgentStatus::tracking;
  } else if (!parent_state_) {
    output.reference = last_reference_;
    output.status = AgentStatus::waiting_for_parent;
  } else {
    output.reference = follower_reference(t, extrapolate(*parent_state_, t), *parent_offset_, params_.wheel_base);
    output.status = AgentStatus::tracking;
  }
  if (output.status != AgentStatus::waiting_for_parent) output.command = control_command(output.reference);
  output.command = limit_wheel_speeds(output.command, params_.wheel_base, params_.max_wheel_speed);
  if (open_loop_) open_loop_->advance(output.command, params_.dt);
  last_reference_ = output.reference;
  last_command_ = output.command;
  return output;
}

FrameBroadcast RobotAgent::broadcast(double t) const {
  // α is the planned one: a follower's reference carries no turn-rate rate, and without it its own
  // followers' ω = (ṗ × p̈)/|ṗ|² would miss a term that grows as 1/v when the formation slows to a stop.
  return {t, estimate(), last_reference_.v, last_reference_.omega, last_reference_.accel,
          reference_.frame_motion(t).alpha};
}

}  // namespace formation
