#include "formation/control/robot_agent.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include "formation/core/angles.hpp"
#include "formation/core/same_bits.hpp"
#include "formation/planning/follower.hpp"

namespace formation {

namespace {
// The pursuit laws' reference path: its points every kPathStep of plan time, from kPathBehind before now
// (a robot that fell behind still finds itself on it) to kPathAhead after (4 m at the default 1 m/s,
// beyond the longest default look-ahead, 1.8 m, with room for a robot that trails its reference point).
constexpr double kPathStep = 0.1;
constexpr double kPathBehind = 2.0;
constexpr double kPathAhead = 4.0;
}  // namespace

RobotAgent::RobotAgent(const AgentParams& params, std::string name, const ReferenceSource& reference,
                       const Pose2& initial_pose, std::optional<OffsetSchedule> parent_offset)
    : RobotAgent(std::make_shared<const AgentParams>(params), std::move(name), reference, initial_pose,
                 std::move(parent_offset)) {}

namespace {
const AgentParams& shared_params(const std::shared_ptr<const AgentParams>& params) {
  if (!params) throw std::invalid_argument("RobotAgent: no parameters (a null std::shared_ptr<const AgentParams>)");
  return *params;
}
}  // namespace

RobotAgent::RobotAgent(std::shared_ptr<const AgentParams> params, std::string name, const ReferenceSource& reference,
                       const Pose2& initial_pose, std::optional<OffsetSchedule> parent_offset)
    : params_(shared_params(params)),
      parent_horizon_(params_.parent_horizon()),
      reference_(reference),
      parent_offset_(parent_offset),
      last_reference_(reference.reference(0.0)),
      steered_(initial_pose),
      localizer_(params_.uwb, params_.ekf, {initial_pose.x, initial_pose.y, initial_pose.heading}),
      shared_params_(std::move(params)),
      name_(std::move(name)) {
  if (parent_offset_ && params_.control.mode == ControlMode::open_loop) {
    // A chord's heading is turned to over a broadcast period, and no faster than over a UWB period: the
    // chords come from estimates that each fix moves, and a turn within one control step saturates the wheels.
    open_loop_.emplace(parent_offset_->initial(), params_.control.open_loop_min_chord,
                       1.0 / std::max(params_.broadcast_interval(), 1.0 / params_.uwb.rate));
  }
}

void RobotAgent::on_odometry(const WheelSpeeds& measured, double dt) {
  const Eigen::Vector2d body = body_velocity(measured, params_.wheel_base);
  measured_ = {body.x(), body.y()};
  localizer_.on_odometry(body.x(), body.y(), dt);
}

void RobotAgent::on_odometry(std::span<RobotAgent> agents, std::span<const WheelSpeeds> measured, double dt) {
  if (measured.size() != agents.size()) throw std::invalid_argument("RobotAgent::on_odometry: arrays of one size (" + std::to_string(agents.size()) +
                                " agents, " + std::to_string(measured.size()) + " encoder readings)");
  constexpr std::size_t kBlock = 64;
  Localizer* localizers[kBlock];
  Eigen::Vector2d speeds[kBlock];
  for (std::size_t first = 0; first < agents.size(); first += kBlock) {
    const std::size_t n = std::min(kBlock, agents.size() - first);
    for (std::size_t i = 0; i < n; ++i) {
      RobotAgent& agent = agents[first + i];
      speeds[i] = body_velocity(measured[first + i], agent.params_.wheel_base);
      agent.measured_ = {speeds[i].x(), speeds[i].y()};
      localizers[i] = &agent.localizer_;
    }
    Localizer::on_odometry(std::span(localizers, n), std::span(speeds, n), dt);
  }
}

UwbStatus RobotAgent::on_ranges(std::span<const RangeMeasurement> ranges) { return localizer_.on_ranges(ranges); }

void RobotAgent::on_ranges(std::span<RobotAgent> agents, std::span<const std::vector<RangeMeasurement>> ranges,
                           std::span<UwbStatus> statuses) {
  if (ranges.size() != agents.size() || statuses.size() != agents.size()) {
    throw std::invalid_argument("RobotAgent::on_ranges: arrays of one size (" + std::to_string(agents.size()) +
                                " agents, " + std::to_string(ranges.size()) + " range sets, " +
                                std::to_string(statuses.size()) + " statuses)");
  }
  std::vector<Localizer*> localizers(agents.size());
  for (std::size_t i = 0; i < agents.size(); ++i) localizers[i] = &agents[i].localizer_;
  Localizer::on_ranges(localizers, ranges, statuses);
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

Pose2 RobotAgent::estimate() const {
  const Eigen::Vector3d pose = localizer_.pose();
  return {pose.x(), pose.y(), pose.z()};
}

AgentOutput RobotAgent::brake(double t, double elapsed) {
  AgentOutput output;
  output.status = AgentStatus::parent_lost;
  output.reference = last_reference_;
  const double speed = std::abs(last_command_.v);
  const double slower = std::max(0.0, speed - params_.control.max_decel * elapsed);
  const double scale = speed > 0.0 ? slower / speed : 0.0;
  output.command = {last_command_.v * scale, last_command_.omega * scale};
  keep_clear(t, output);
  last_command_ = output.command;
  if (open_loop_) open_loop_->advance(output.command, params_.dt);
  return output;
}


PursuitOutput RobotAgent::pursue(double t, const ReferenceState& reference) {
  const auto first = static_cast<long long>(std::floor((t - kPathBehind) / kPathStep));
  const auto last = static_cast<long long>(std::ceil((t + kPathAhead) / kPathStep));
  while (!planned_.empty() && first_planned_ < first) {
    planned_.pop_front();
    ++first_planned_;
  }
  if (planned_.empty() || first_planned_ > first) {
    planned_.clear();
    first_planned_ = first;
  }
  for (auto k = first_planned_ + static_cast<long long>(planned_.size()); k <= last; ++k) {
    const ReferenceState point = reference_.reference(std::max(0.0, static_cast<double>(k) * kPathStep));
    planned_.emplace_back(point.x, point.y);
  }
  // The planned path moved rigidly so that its point at t is the on-line reference: a follower's reference
  // comes from its parent's broadcast (its parent's own reference, or the leader's estimate), so its path
  // goes where that frame is. The leader's moves by nothing.
  const ReferenceState planned_now = is_follower() ? reference_.reference(t) : reference;
  const Eigen::Vector2d online(reference.x, reference.y);
  const Eigen::Vector2d anchor(planned_now.x, planned_now.y);
  const double turn = reference.heading - planned_now.heading;
  const double c = std::cos(turn);
  const double s = std::sin(turn);
  path_.clear();
  std::size_t now = planned_.size();
  for (std::size_t j = 0; j < planned_.size(); ++j) {
    const double tj = static_cast<double>(first_planned_ + static_cast<long long>(j)) * kPathStep;
    if (now == planned_.size() && tj >= t) {
      now = path_.size();
      path_.push_back(online);
      if (tj == t) continue;
    }
    const Eigen::Vector2d d = planned_[j] - anchor;
    path_.emplace_back(online.x() + c * d.x() - s * d.y(), online.y() + s * d.x() + c * d.y());
  }
  const double duration = reference_.duration();
  PursuitInput input;
  input.path = path_;
  input.now = now;
  input.reference_speed = reference.v + reference.accel * params_.dt;
  input.speed = last_command_.v;
  input.ends_at_goal = t + kPathAhead >= duration;
  input.reference_ended = t >= duration;
  return pursuit_control(params_.control.law, params_.control.pursuit, estimate(), input);
}

void RobotAgent::on_neighbor_state(std::size_t id, const NeighborState& state) {
  // Both tables reach their full size at once, so that act() never allocates.
  if (neighbors_.capacity() == 0) {
    neighbors_.reserve(kMaxSafetyNeighbors);
    neighbor_now_.reserve(kMaxSafetyNeighbors);
  }
  // A state heard ends the clearance window's proof, and may be older than every other one held.
  clear_window_.reset();
  oldest_ = std::min(oldest_, state.t);
  const Pose2 own = estimate();
  const auto heard_now = [&] {
    return HeardNeighbor{id, state, controlled_point(state.pose, state.v, state.omega, params_.safety.lookahead),
                         std::hypot(state.pose.x - own.x, state.pose.y - own.y)};
  };
  for (HeardNeighbor& heard : neighbors_) {
    if (heard.id == id) {
      if (state.t >= heard.state.t) heard = heard_now();
      return;
    }
  }
  if (neighbors_.size() < kMaxSafetyNeighbors) {
    neighbors_.push_back(heard_now());
    return;
  }
  auto stalest = std::min_element(neighbors_.begin(), neighbors_.end(),
                                  [](const HeardNeighbor& a, const HeardNeighbor& b) { return a.state.t < b.state.t; });
  if (stalest->state.t < state.t) *stalest = heard_now();
}

NeighborState RobotAgent::neighbor_state(double t) const noexcept {
  const Pose2 pose = estimate();
  const Eigen::Matrix2d position = localizer_.covariance().topLeftCorner<2, 2>();
  // The larger eigenvalue of a symmetric 2 × 2 matrix, in closed form.
  const double mean = 0.5 * position.trace();
  const double spread = std::hypot(0.5 * (position(0, 0) - position(1, 1)), position(0, 1));
  // The body's speeds, not the command: the wheels follow a command with a lag (0.12 s for a 1 m/s step on
  // the default drive), and a robot the filter has just told to stop still moves on for that long.
  return {t, pose, measured_.v, measured_.omega, std::sqrt(std::max(0.0, mean + spread))};
}

void RobotAgent::keep_clear(double t, AgentOutput& output) noexcept {
  if (!params_.safety.enabled || (neighbors_.empty() && !params_.obstacles)) return;
  // A neighbour not heard for two UWB periods either left the sensing radius (the two could have moved
  // that far apart since it was heard: forgotten) or went silent: then it is held where it was last
  // extrapolated to, stopped, for safety.silent_time more.
  const double horizon = 2.0 / params_.uwb.rate;
  // While the oldest broadcast is within the horizon (the erasure's own test: rounding is monotone, so it holds
  // for every other), there is nothing to forget. Forgetting leaves the clearance window's proof standing: it
  // held for every neighbour still held.
  if (t - oldest_ > horizon) {
    const double own_speed = std::abs(last_command_.v);
    std::erase_if(neighbors_, [&](const HeardNeighbor& heard) {
      const double age = t - heard.state.t;
      if (age <= horizon) return false;
      return age > horizon + params_.safety.silent_time ||
             heard.distance + (std::abs(heard.state.v) + own_speed) * age >= params_.safety.sensing_radius;
    });
    oldest_ = std::numeric_limits<double>::infinity();
    for (const HeardNeighbor& heard : neighbors_) oldest_ = std::min(oldest_, heard.state.t);
  }
  const NeighborState self = neighbor_state(t);
  const SafetySelf me{self.pose, self.position_std, params_.radius, params_.wheel_base, params_.max_wheel_speed};
  // A follower braking for its lost parent does not drive to a reference it no longer has.
  const bool deadlocked =
      hold_.deadlocked(t, params_.safety.deadlock_time) && output.status != AgentStatus::parent_lost;
  // The deadlock rule drives at up to half the wheels' limit, at the tracking law's along-track gain.
  const VelocityCommand nominal =
      deadlocked ? limit_wheel_speeds(yield_right(self.pose, output.reference, params_.control.gains.k_x,
                                                  0.5 * params_.max_wheel_speed, params_.safety.lookahead),
                                      params_.wheel_base, params_.max_wheel_speed)
                 : output.command;
  // The obstacles' working memory reaches its size in the first steps; a bad_alloc there ends the process.
  if (params_.obstacles) obstacle_constraints(*params_.obstacles, me, params_.safety, obstacle_scratch_, statics_);
  // A command that provably keeps every neighbour's constraint is the filter's answer, to the bit: most steps
  // need neither the extrapolations nor the constraints (keeps_clear_of). A proof with room to spare (the
  // window, until the next broadcast) serves the next steps too, as long as the robot stays within it, so
  // that they read no neighbour at all.
  const ControlledPoint own = controlled_point(self.pose, nominal.v, nominal.omega, params_.safety.lookahead);
  const ClearanceSlack room{1.0 / params_.uwb.rate, kClearPosition, kClearVelocity, kClearPositionStd};
  bool clear = false;
  if (statics_.empty()) {
    clear = clear_window_ && t <= clear_window_->until &&
            (own.position - clear_window_->own.position).norm() <= room.position &&
            (own.velocity - clear_window_->own.velocity).norm() <= room.velocity &&
            self.position_std <= clear_window_->position_std + room.position_std;
    const auto keeps_clear = [&](const ClearanceSlack& slack) {
      return std::all_of(neighbors_.begin(), neighbors_.end(), [&](const HeardNeighbor& n) {
        return keeps_clear_of(me, own, n.state, n.point, t, horizon, params_.safety, slack);
      });
    };
    if (!clear && keeps_clear(room)) {
      clear_window_ = ClearWindow{t + room.duration, own, self.position_std};
      clear = true;
    } else if (!clear) {
      clear_window_.reset();
      clear = keeps_clear({});
    }
  }
  neighbor_now_.clear();
  if (!clear) {
    for (const HeardNeighbor& heard : neighbors_)
      neighbor_now_.push_back(extrapolate_neighbor(heard.state, t, horizon));
  }
  const SafetyOutcome safe = clear ? SafetyOutcome{nominal, SafetyAction::none}
                                   : safety_filter(me, nominal, neighbor_now_, params_.safety, statics_);
  // Held: the filter acts and the robot, far from its reference, gets no nearer to it (it may be still or
  // going to and fro). Long enough, and it yields to its right until it is near its place.
  const double error = std::hypot(output.reference.x - self.pose.x, output.reference.y - self.pose.y);
  hold_.update(t, safe.action != SafetyAction::none, error, params_.safety.deadlock_time);
  output.safety = deadlocked && safe.action == SafetyAction::none ? SafetyAction::adjusted : safe.action;
  if (output.safety == SafetyAction::none) return;
  const VelocityCommand limited = limit_wheel_speeds(safe.command, params_.wheel_base, params_.max_wheel_speed);
  output.safety_change = {limited.v - output.command.v, limited.omega - output.command.omega};
  output.command = limited;
}

void RobotAgent::track_gap(const GapExtrapolation& carried, double elapsed) noexcept {
  if (carried.gap <= 0.0) {
    in_gap_ = false;
    return;
  }
  if (!in_gap_) ++gaps_.count;
  in_gap_ = true;
  gaps_.total_s += elapsed;
  gaps_.longest_s = std::max(gaps_.longest_s, carried.gap);
  gaps_.max_uncertainty_m = std::max(gaps_.max_uncertainty_m, carried.uncertainty);
}

std::optional<RobotAgent::ParentMotion> RobotAgent::parent_motion(double t) const {
  if (!is_follower() || !parent_state_) return std::nullopt;
  ParentMotion motion{*parent_state_, t, parent_horizon(), params_.control.max_decel, {}};
  motion.carried = extrapolate_over_gap(motion.state, t, motion.horizon, motion.max_accel);
  return motion;
}

namespace {
// A sibling's motion stands in only for the very same broadcast.
bool same_broadcast(const FrameBroadcast& a, const FrameBroadcast& b) noexcept {
  return same_bits(a.t, b.t) && same_bits(a.pose.x, b.pose.x) && same_bits(a.pose.y, b.pose.y) &&
         same_bits(a.pose.heading, b.pose.heading) && same_bits(a.v, b.v) && same_bits(a.omega, b.omega) &&
         same_bits(a.accel, b.accel) && same_bits(a.alpha, b.alpha);
}
}  // namespace

RobotAgent::Step RobotAgent::begin_act(double t, const ParentMotion* sibling) {
  const double elapsed = std::max(0.0, t - last_step_time_);
  last_step_time_ = t;
  Step step;
  AgentOutput& output = step.output;
  if (is_follower() && parent_state_ && t - last_parent_time_ > params_.control.parent_timeout) {
    in_gap_ = false;  // the failsafe, not the extrapolation, has it now
    output = brake(t, elapsed);
    step.finished = true;
    return step;
  }
  if (!is_follower()) {
    output.reference = reference_.reference(t);
    output.status = t > reference_.duration() ? AgentStatus::holding : AgentStatus::tracking;
  } else if (!parent_state_) {
    output.reference = last_reference_;
    output.status = AgentStatus::waiting_for_parent;
  } else {
    const double horizon = parent_horizon();
    const bool shared = sibling != nullptr && same_bits(sibling->t, t) && same_bits(sibling->horizon, horizon) &&
                        same_bits(sibling->max_accel, params_.control.max_decel) &&
                        same_broadcast(sibling->state, *parent_state_);
    const GapExtrapolation carried =
        shared ? sibling->carried : extrapolate_over_gap(*parent_state_, t, horizon, params_.control.max_decel);
    track_gap(carried, elapsed);
    output.reference =
        parent_offset_->constant()
            ? follower_reference(t, carried.frame, parent_offset_->initial(), carried.tangent, params_.wheel_base)
            : follower_reference(t, carried.frame, parent_offset_->at(t), carried.tangent, params_.wheel_base);
    output.status = AgentStatus::tracking;
  }
  if (output.status == AgentStatus::waiting_for_parent) return step;
  if (params_.control.mode == ControlMode::open_loop) {
    output.command = open_loop_ ? open_loop_->command(params_.dt)
                                : VelocityCommand{output.reference.v, output.reference.omega};
  } else if (params_.control.law != TrackingLaw::kanayama) {
    const PursuitOutput pursuit = pursue(t, output.reference);
    output.command = pursuit.command;
    output.lookahead = pursuit.lookahead;
  } else {
    // The command acts over the coming step, so feed forward the speed the reference will have at its end.
    ReferenceState ahead = output.reference;
    ahead.v += ahead.accel * params_.dt;
    step.tracking = Tracking{ahead, estimate()};
  }
  return step;
}

AgentOutput RobotAgent::finish_act(double t, const Step& step) {
  AgentOutput output = step.output;
  if (step.finished) return output;
  output.command = limit_wheel_speeds(output.command, params_.wheel_base, params_.max_wheel_speed);
  // The filter sees the command the wheels can drive; what it changes is limited again.
  keep_clear(t, output);
  // The mode first: a closed-loop step never loads open_loop_'s cache line.
  if (params_.control.mode == ControlMode::open_loop && open_loop_) open_loop_->advance(output.command, params_.dt);
  last_reference_ = output.reference;
  if (output.status == AgentStatus::tracking) steer(t, output.reference);
  last_command_ = output.command;
  return output;
}

AgentOutput RobotAgent::act(double t, const ParentMotion* sibling) {
  Step step = begin_act(t, sibling);
  if (step.tracking) {
    step.output.command = kanayama_control(step.tracking->reference, step.tracking->estimate, params_.control.gains);
  }
  return finish_act(t, step);
}

void RobotAgent::steer(double t, const ReferenceState& reference) noexcept {
  // At rest a reference's heading is its parent's by convention (reference_from_motion), not a direction of
  // motion: the frame keeps the heading it last moved with, the plan's heading at rest.
  const bool moving = reference.v != 0.0 || reference.accel != 0.0;
  steered_ = {reference.x, reference.y, moving ? reference.heading : steered_.heading};
  steered_at_ = t;
}

FrameBroadcast RobotAgent::broadcast(double t) const {
  // A follower that tracked at t hands on the frame it steers to, not where it is: its children's references
  // then compose its ancestors' references, and its own tracking error does not add to theirs down a chain
  // (string stability, docs/design.md "Trees of followers at run time").
  const Pose2 pose = is_follower() && same_bits(steered_at_, t) ? steered_ : estimate();
  // α is the planned one: a follower's reference carries no turn-rate rate, and without it its own
  // followers' ω = (ṗ × p̈)/|ṗ|² would miss a term that grows as 1/v when the formation slows to a stop.
  return {t, pose, last_reference_.v, last_reference_.omega, last_reference_.accel, reference_.frame_motion(t).alpha};
}

}  // namespace formation
