// A robot's process (leader or follower): the RobotAgent on the measurements the world publishes and
// the state its parent broadcasts, answering every step of the world's clock.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>
#include <utility>
#include <vector>

#include "formation/control/robot_agent.hpp"
#include "formation/core/kinematics.hpp"
#include "formation/core/validation.hpp"
#include "formation/dds/entities.hpp"
#include "formation/dds/messages.hpp"
#include "formation/dds/nodes.hpp"
#include "formation/io/plan_output.hpp"
#include "formation/localization/localizer.hpp"
#include "formation/sim/plan_reference.hpp"
#include "formation/sim/simulator.hpp"

namespace formation::dds {

namespace {

using Clock = std::chrono::steady_clock;

/// Wall s a node waits for its peers' endpoints to match before it says READY without them: half the
/// world's default --start-timeout (60 s), so that the world still starts with it.
constexpr double kConnectTimeout = 30.0;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

std::string format_time(double t) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(2);
  out << t;
  return out.str();
}

/// A robot that starts while the run is under way does not know where it is: it takes its position
/// from its first UWB fix and its heading from its plan, so its filter starts with wider uncertainty.
AgentParams rejoin_params(AgentParams params) {
  params.ekf.initial_position_std = std::max(params.ekf.initial_position_std, 0.5);
  params.ekf.initial_heading_std = std::max(params.ekf.initial_heading_std, 0.5);
  return params;
}

class RobotNode;

/// The robots one process runs (`node follower --robot a --robot b`, docs/dds.md, "Several robots in one
/// process"): one participant, one lock over every robot's state, held by a robot's main thread except
/// while it waits, and taken by the receive thread's listeners when free.
struct Host {
  std::mutex mutex;
  std::vector<RobotNode*> robots;
  /// Robots that wrote their step's command and hold back their other writes (broadcast, odometry,
  /// status) until every robot of the process waiting for the same parent state has written its own.
  std::vector<RobotNode*> deferred;
  bool closed{false};  ///< every robot's run is over: the listeners do nothing more
};

/// The host whose lock this thread holds, if any: a write of one of its robots delivers to another one's
/// reader on the writer's thread (a participant that hears itself), whose listener then only marks it.
thread_local const Host* holding = nullptr;

class RobotNode {
 public:
  RobotNode(const Scenario& scenario, const Plan& plan, std::size_t index, const NodeOptions& options,
            Participant& participant, Host& host, std::ostream& log)
      : scenario_(scenario),
        plan_(plan),
        agent_params_(scenario.agent()),
        rejoin_params_(rejoin_params(agent_params_)),
        reference_(plan, index),
        index_(index),
        name_(plan.robots.at(index).name),
        parent_(plan.robots.at(index).parent),
        depth_(plan.depth_of(index)),
        followers_(plan.children_of(index).size()),
        options_(options),
        log_(log),
        times_(sample_times(run_duration(scenario, plan), scenario.sim.dt), scenario.sim.dt),
        period_(ranging_period(scenario)),
        broadcast_period_(broadcast_period(scenario)),
        tags_(scenario.uwb.body_tags().size()),
        host_(host),
        participant_(participant),
        joints_(participant_, topic_name(name_, RobotTopic::joint_states), QosProfile::latest_state),
        uwb_(participant_, topic_name(name_, RobotTopic::uwb_ranges), QosProfile::latest_state),
        cmd_(participant_, topic_name(name_, RobotTopic::cmd_vel), QosProfile::ros_default),
        odom_(participant_, topic_name(name_, RobotTopic::odom), QosProfile::ros_default),
        status_(participant_, topic_name(name_, RobotTopic::status), QosProfile::ros_default),
        state_out_(participant_, topic_name(name_, RobotTopic::frame_broadcast), QosProfile::ros_default),
        waitset_(participant_),
        woken_(participant_),
        safety_(scenario.safety.enabled && plan.robots.size() > 1),
        twist_variance_(body_velocity_variance(scenario.sim.odometry_noise, scenario.robot.wheel_base)) {
    // Listening, the main thread waits for what the listeners leave to it (woken_), not for every sample.
    const auto watch = [this](const auto& reader) {
      if (!listening()) waitset_.attach(reader.condition());
    };
    if (listening()) waitset_.attach(woken_.get());
    watch(joints_);
    watch(uwb_);
    if (!parent_.empty()) {
      parent_in_.emplace(participant_, topic_name(parent_, RobotTopic::frame_broadcast), QosProfile::latest_state);
      watch(*parent_in_);
    }
    if (safety_) {
      // Every robot's state, on a topic of its own: a reader keeps the newest of each (keep last 1), which
      // is all a safety filter uses; the nodes decide who is near, as the simulator does.
      neighbor_out_.emplace(participant_, topic_name(name_, RobotTopic::neighbor_state), QosProfile::ros_clock);
      neighbor_in_.reserve(plan.robots.size() - 1);
      for (std::size_t j = 0; j < plan.robots.size(); ++j) {
        if (j == index_) continue;
        neighbor_in_.push_back(
            {j, Reader<NeighborStateMsg>(participant_, topic_name(plan.robots[j].name, RobotTopic::neighbor_state),
                                         QosProfile::ros_clock)});
        watch(neighbor_in_.back().reader);
      }
      neighbor_waited_.assign(plan.robots.size(), true);
    }
    participant_.announce_node(name_);  // `ros2 node list` shows /<robot>
  }

  int run() {
    hold();
    try {
      // Without an emulated link, the inputs are acted on where they arrive (Cyclone's receive thread) when
      // they complete a step; an emulated link holds samples until due, which only this thread's waits keep.
      if (listening()) {
        const auto listen = [this](auto& reader) { reader.on_data_available(&RobotNode::on_data, this); };
        listen(joints_);
        listen(uwb_);
        if (parent_in_) listen(*parent_in_);
        for (NeighborIn& in : neighbor_in_) listen(in.reader);
      }
      const int code = run_steps();
      closed_ = true;
      release();
      return code;
    } catch (...) {
      // A robot that fails lets the host's lock go: the process's other robots end, rather than wait on it.
      closed_ = true;
      if (held_.owns_lock()) release();
      throw;
    }
  }

  /// With the host's lock held, before this thread lets it go: answers the robots that writes of this
  /// process made ready (their listeners only marked them), and sends the held-back writes once no robot
  /// still waits for the state they wait for.
  static void settle(Host& host) {
    for (bool again = true; again;) {
      again = false;
      for (RobotNode* robot : host.robots) {
        if (!robot->dirty_) continue;
        robot->dirty_ = false;
        robot->act_held();
        again = true;
      }
      if (!host.deferred.empty() && std::none_of(host.deferred.begin(), host.deferred.end(),
                                                 [&](const RobotNode* robot) { return awaited(host, robot); })) {
        flush(host);
        again = true;
      }
    }
  }

 private:
  /// The listeners act on arrivals (run()); with an emulated link the main thread does all.
  [[nodiscard]] bool listening() const noexcept { return !participant_.link(); }

  /// The receive thread's turn: when the main thread is blocked in a wait, acts on the newest step if
  /// its inputs are all there (what the main thread would do on waking, without the wake-up). What it
  /// leaves (the main thread busy, the run's last step; in real time a step it could not act on) wakes
  /// the main thread; a step it answered, or in lock step one still incomplete, does not (answer_latest).
  static void on_data(dds_entity_t reader, void* arg) { static_cast<RobotNode*>(arg)->act_on_arrival(reader); }

  void act_on_arrival(dds_entity_t reader) {
    if (holding == &host_) {
      dirty_ = true;  // this thread holds the lock and settles before it lets it go
      return;
    }
    const std::unique_lock lock(host_.mutex, std::try_to_lock);
    if (!lock.owns_lock()) {
      woken_.trigger();
      return;
    }
    if (host_.closed) return;
    holding = &host_;
    act_held(reader);
    settle(host_);
    holding = nullptr;
  }

  /// act_on_arrival with the lock held, for samples of `reader` (0: of any reader).
  void act_held(dds_entity_t reader = 0) {
    if (closed_) return;
    if (!started_ || !answer_latest(reader)) woken_.trigger();
  }

  /// The lock, for this robot's main thread. Held-back writes go out now: a robot they waited for may not
  /// answer from the receive thread (its sample lost, or taken here), and none waits longer than a wait.
  void hold() {
    held_.lock();
    holding = &host_;
    if (!host_.deferred.empty()) flush(host_);
  }

  void release() {
    settle(host_);
    holding = nullptr;
    held_.unlock();
  }

  /// True when a sibling of `robot` in `host` (another robot of the same parent) waits, in lock step,
  /// only for the parent's state of a step it has not answered: that state reaches it on this delivery,
  /// right after `robot`'s. (A child of `robot` waits for `robot`'s own writes, which are not held back
  /// for it.)
  static bool awaited(const Host& host, const RobotNode* robot) {
    for (const RobotNode* other : host.robots) {
      if (other != robot && other->parent_ == robot->parent_ && other->awaits_parent_state()) return true;
    }
    return false;
  }

  [[nodiscard]] bool awaits_parent_state() const {
    if (!listening() || real_time() || !started_ || closed_ || !parent_in_ || !wait_for_parent_ ||
        joint_buffer_.empty())
      return false;
    const std::size_t step = joint_buffer_.rbegin()->first;
    return !answered(step) && broadcasting(step) && inputs_but_parent_complete(step) && !have_parent_state(step);
  }

  /// Sends every held-back write, in the order the robots answered.
  static void flush(Host& host) {
    for (RobotNode* robot : std::exchange(host.deferred, {})) robot->write_deferred();
  }

  /// act_on_arrival with the node's state held: answers the newest step when its inputs are all in, or
  /// prepares it when only the parent's state is missing. True when that leaves the main thread nothing
  /// to do: it answered a step that is not the run's last, or, in lock step, the step waits for more
  /// inputs, whose timeouts the main thread keeps from the step's arrival, waking on its own at least
  /// every idle_wait() (a wake-up per partial arrival would cost two context switches a message).
  bool answer_latest(dds_entity_t reader) {
    poll(reader);
    if (joint_buffer_.empty()) return !real_time() && !answered(times_.size() - 1);
    const std::size_t latest = joint_buffer_.rbegin()->first;
    if (answered(latest)) return !real_time() && !answered(times_.size() - 1);
    if (inputs_complete(latest)) {
      answer_up_to(latest);
      return !answered(times_.size() - 1);
    }
    if (worth_preparing(latest)) static_cast<void>(prepare_step(latest));
    return true;
  }

  /// s the main thread waits when it has no step to wait for: listening in lock step, nothing wakes it
  /// for a step's first inputs (answer_latest), so within half a reply timeout it sees a step the
  /// listeners could not answer and keeps its timeouts (wait_for_step_inputs, from the step's arrival).
  [[nodiscard]] double idle_wait() const {
    return listening() && !real_time() ? std::clamp(options_.reply_timeout / 2.0, 0.001, 0.1) : 0.1;
  }

  /// When the encoders of `step` were taken, if it is the newest step heard; else now.
  [[nodiscard]] Clock::time_point arrival_of(std::size_t step) const {
    return newest_arrival_ && newest_arrival_->first == step ? newest_arrival_->second : Clock::now();
  }

  /// Blocks in the wait set with the node's state released to the receive thread (act_on_arrival).
  /// Every caller polls after it, so a trigger the reset clears is not lost.
  void wait_released(double seconds) {
    release();
    static_cast<void>(waitset_.wait(seconds));
    woken_.reset();
    hold();
  }

  [[nodiscard]] bool answered(std::size_t step) const { return last_step_ && *last_step_ >= step; }

  int run_steps() {
    info("started: robot " + name_ + (parent_.empty() ? " (formation leader)" : ", follows " + parent_) + ", domain " +
         std::to_string(options_.domain) + ", " + std::to_string(times_.size()) + " steps" +
         (real_time() ? ", real time (acting on the newest messages, never waiting for one)" : ", lock step"));
    if (participant_.link()) info("emulated link (test only): " + to_string(*participant_.link()));
    if (!wait_for_first_step()) return finish(kExitStopped);
    started_ = true;
    while (!stop_requested()) {
      poll();
      watch_peers();
      if (world_gone_) {
        // The run's last steps may not have reached this node (lost, or late in real time): the world ended it.
        if (latest_world_step_ &&
            times_.at(*latest_world_step_) + scenario_.control.parent_timeout >= times_.at(times_.size() - 1)) {
          info("the world has ended the run; its last steps (from t = " + format_time(times_.at(*latest_world_step_)) +
               " s) did not reach this node");
          return finish(kExitOk);
        }
        info("the world's publishers are gone before the end of the run: exiting");
        return finish(kExitFailed);
      }
      if (!answered(times_.size() - 1) &&
          (joint_buffer_.empty() || (last_step_ && joint_buffer_.rbegin()->first <= *last_step_))) {
        wait_released(idle_wait());
        continue;
      }
      if (!answered(times_.size() - 1)) {
        const std::size_t latest = joint_buffer_.rbegin()->first;
        wait_for_step_inputs(latest);
        answer_up_to(latest);
      }
      if (answered(times_.size() - 1)) {
        info("answered the run's last step (t = " + format_time(times_.at(times_.size() - 1)) + " s)");
        // The answer went out best effort: deleting the writers at once could let the world learn of
        // their end before their last samples. So the node stays until the world has gone (at most 2 s).
        static_cast<void>(wait_until([&] { return joints_.matched() == 0; }, 2.0));
        return finish(kExitOk);
      }
    }
    return finish(kExitStopped);
  }

 private:
  /// Acts on every step buffered up to `latest`, answering `latest` only (catching up).
  void answer_up_to(std::size_t latest) {
    for (auto it = joint_buffer_.begin(); it != joint_buffer_.end() && it->first <= latest; ++it) {
      if (last_step_ && it->first <= *last_step_) continue;
      process_step(it->first, it->first == latest);
    }
    joint_buffer_.erase(joint_buffer_.begin(), joint_buffer_.upper_bound(latest));
    // In real time, ranges that arrive after their step's encoders are fused at the next step.
    if (!real_time()) uwb_buffer_.erase(uwb_buffer_.begin(), uwb_buffer_.upper_bound(latest));
  }

  [[nodiscard]] std::optional<OffsetSchedule> parent_offset() const {
    return index_ == 0 ? std::nullopt : std::optional(plan_.robots[index_].offsets());
  }

  void info(const std::string& text) { log_line(log_, name_ + ": " + text); }

  /// --rate > 0: the world follows the clock, and so does the node: it acts on each step's encoders as
  /// they arrive, with the newest ranges and parent state it has, and waits for nothing.
  [[nodiscard]] bool real_time() const noexcept { return options_.rate > 0.0; }

  /// Connected in both directions to the world, the parent, the children and (with the safety filter) every
  /// other robot: each writer has matched the readers it knows of, and each reader its writer. Then READY,
  /// so that the first step's states reach every reader (best effort: a sample before the match is lost).
  [[nodiscard]] std::string missing_connections() const {
    std::string missing;
    const auto need = [&missing](bool ok, const std::string& what) {
      if (!ok) missing += (missing.empty() ? "" : ", ") + what;
    };
    need(joints_.matched() > 0, "world on " + joints_.topic());
    need(uwb_.matched() > 0, "world on " + uwb_.topic());
    need(cmd_.matched() > 0 && odom_.matched() > 0 && status_.matched() > 0, "world reading this robot's topics");
    if (parent_in_) need(parent_in_->matched() > 0, parent_ + " on " + parent_in_->topic());
    need(state_out_.matched() >= followers_, std::to_string(followers_) + " followers on " + state_out_.topic());
    if (neighbor_out_) {
      need(neighbor_out_->matched() >= neighbor_in_.size(),
           std::to_string(neighbor_in_.size()) + " other robots on " + neighbor_out_->topic());
      for (const NeighborIn& in : neighbor_in_) {
        need(in.reader.matched() > 0, plan_.robots[in.sender].name + " on " + in.reader.topic());
      }
    }
    return missing;
  }

  bool wait_for_first_step() {
    const Clock::time_point start = Clock::now();
    Clock::time_point last_ready{};
    double next_report = 5.0;
    bool announced = false;
    while (!stop_requested()) {
      poll();
      if (!joint_buffer_.empty()) return true;
      const std::string missing = missing_connections();
      ready_at_start_ = missing.empty();
      // Bounded: past kConnectTimeout the node says READY with what it has, and names what it lacks.
      const bool timed_out = !missing.empty() && seconds_since(start) > kConnectTimeout;
      if (missing.empty() || timed_out) {
        if (!announced) {
          info(missing.empty() ? "connected; ready"
                               : "ready without " + missing + " (not matched after " + format_time(kConnectTimeout) +
                                     " s): the first messages to or from them may be lost");
        }
        announced = true;
        if (Clock::now() - last_ready > std::chrono::milliseconds(100)) {
          NodeStatus ready;
          static_cast<void>(status_.write(make_status(0.0, ready)));
          last_ready = Clock::now();
        }
      } else if (seconds_since(start) > next_report) {
        info("waiting for " + missing);
        next_report += 5.0;
      }
      wait_released(0.05);
    }
    return false;
  }

  /// Takes every message received and files the valid ones by step; drops and counts the others. With
  /// `only` (a reader's handle: the listener's), the encoders, whose step the other checks go by, and that
  /// reader only: what the others hold their own listeners take (each dds_take costs a lock round trip).
  void poll(dds_entity_t only = 0) {
    const auto wanted = [only](const auto& reader) { return only == 0 || only == reader.get(); };
    const double wheel_radius = scenario_.motor.nominal.wheel_radius;
    const double max_wheel = scenario_.robot.max_wheel_speed;
    joints_.take_each([&](const JointStateMsg& msg) {
      const auto checked = check_joint_state(msg, wheel_radius, max_wheel);
      if (!checked.ok()) return drop(joints_.topic(), checked.reason);
      const std::optional<std::size_t> step = times_.index_of(checked.value.t);
      if (!step) return drop(joints_.topic(), DropReason::malformed);
      if (last_step_ && *step <= *last_step_) return drop(joints_.topic(), DropReason::stale);
      joint_buffer_[*step] = checked.value.value;
      last_world_message_ = Clock::now();
      if (!newest_arrival_ || newest_arrival_->first < *step) newest_arrival_ = {*step, *last_world_message_};
      latest_world_step_ = std::max(latest_world_step_.value_or(0), *step);
    });
    if (wanted(uwb_)) {
      uwb_.take_each([&](const UwbRangesMsg& msg) {
        const auto checked = check_uwb_ranges(msg, name_, tags_, scenario_.uwb.anchors.size(), scenario_.uwb.max_range);
        if (!checked.ok()) return drop(uwb_.topic(), checked.reason);
        const std::optional<std::size_t> step = times_.index_of(checked.value.t);
        if (!step) return drop(uwb_.topic(), DropReason::malformed);
        const std::optional<std::size_t> used = real_time() ? last_ranges_step_ : last_step_;
        if (used && *step <= *used) return drop(uwb_.topic(), DropReason::stale);
        uwb_buffer_.try_emplace(*step, tags_).first->second.add(checked.value.value);
      });
    }
    if (parent_in_ && wanted(*parent_in_)) {
      parent_in_->take_each([&](const FrameBroadcastMsg& msg) {
        const auto checked = check_frame_broadcast(msg);
        if (!checked.ok()) return drop(parent_in_->topic(), checked.reason);
        // Not ahead of the world's clock by more than a step (the world may be one step on); in real time,
        // where the world's latest encoders may be lost or late, by no more than the failsafe's timeout.
        const double now = latest_world_step_ ? times_.at(*latest_world_step_) : 0.0;
        const double ahead = real_time() ? scenario_.control.parent_timeout : 1.5 * times_.dt();
        if (checked.value.t > now + ahead) return drop(parent_in_->topic(), DropReason::future);
        parent_buffer_.emplace(checked.value.t, checked.value);
        if (!wait_for_parent_) {
          info("state from " + parent_ + " again (t = " + format_time(checked.value.t) + " s)");
          wait_for_parent_ = true;
        }
      });
    }
    for (NeighborIn& in : neighbor_in_) {
      if (!wanted(in.reader)) continue;
      in.reader.take_each([&](const NeighborStateMsg& msg) {
        const auto checked = check_neighbor_state(msg);
        if (!checked.ok()) return drop(in.reader.topic(), checked.reason);
        const std::optional<std::size_t> step = times_.index_of(checked.value.t);
        if (!step || !ranging(*step)) return drop(in.reader.topic(), DropReason::malformed);
        const double now = latest_world_step_ ? times_.at(*latest_world_step_) : 0.0;
        if (checked.value.t > now + 1.5 * times_.dt()) return drop(in.reader.topic(), DropReason::future);
        if (last_step_ && *step < *last_step_) return drop(in.reader.topic(), DropReason::stale);
        neighbor_buffer_[*step][in.sender] = checked.value;
        if (!neighbor_waited_[in.sender]) {
          info("state from " + plan_.robots[in.sender].name + " again (t = " + format_time(checked.value.t) + " s)");
          neighbor_waited_[in.sender] = true;
        }
      });
    }
  }

  void drop(const std::string& topic, DropReason reason) {
    dropped_.record(reason);
    auto& count = drops_by_topic_[topic + " (" + to_string(reason) + ")"];
    if (count++ == 0) info("dropped a message on " + topic + ": " + to_string(reason) + " (counting further ones)");
  }

  [[nodiscard]] bool ranging(std::size_t step) const noexcept { return step % period_ == 0; }
  /// A step at which the parent broadcasts (broadcasts_at, as in the simulator).
  [[nodiscard]] bool broadcasting(std::size_t step) const noexcept { return broadcasts_at(step, broadcast_period_); }

  /// Every tag's ranges of the step are buffered.
  [[nodiscard]] bool have_all_ranges(std::size_t step) const {
    const auto found = uwb_buffer_.find(step);
    return found != uwb_buffer_.end() && found->second.complete();
  }

  /// The newest ranges buffered for a step up to `step`.
  [[nodiscard]] std::map<std::size_t, StepRanges>::iterator newest_ranges(std::size_t step) {
    auto after = uwb_buffer_.upper_bound(step);
    return after == uwb_buffer_.begin() ? uwb_buffer_.end() : std::prev(after);
  }

  /// A broadcast of the parent for the step's time is buffered.
  [[nodiscard]] bool have_parent_state(std::size_t step) const {
    const double t = times_.at(step);
    const auto found = parent_buffer_.lower_bound(t - 0.25 * times_.dt());
    return found != parent_buffer_.end() && found->first <= t + 0.25 * times_.dt();
  }

  /// The robots whose state of ranging step `step` is not buffered yet, of those still waited for.
  [[nodiscard]] std::vector<std::size_t> unheard(std::size_t step) const {
    std::vector<std::size_t> missing;
    const auto heard = neighbor_buffer_.find(step);
    for (const NeighborIn& in : neighbor_in_) {
      if (neighbor_waited_[in.sender] && (heard == neighbor_buffer_.end() || !heard->second.contains(in.sender)))
        missing.push_back(in.sender);
    }
    return missing;
  }

  /// Lock step: a ranging step needs its ranges, a broadcast step the parent's state, the step after a
  /// ranging step every robot's state of it (the simulator's robots hear each other between those two
  /// steps). Real time needs none.
  [[nodiscard]] bool inputs_complete(std::size_t step) const {
    if (real_time()) return true;
    return inputs_but_parent_complete(step) &&
           (!broadcasting(step) || !parent_in_ || !wait_for_parent_ || have_parent_state(step));
  }

  /// Lock step: inputs_complete but for the parent's state.
  [[nodiscard]] bool inputs_but_parent_complete(std::size_t step) const {
    if (!neighbors_heard(step)) return false;
    return !ranging(step) || have_all_ranges(step);
  }

  /// Lock step: on the step after a ranging step, every robot still waited for was heard of that step. A
  /// prepared step was (worth_preparing), and its states are handed to the agent and gone from the buffer
  /// (hear_neighbors): at a broadcast every step, the parent's state then finds the step complete.
  [[nodiscard]] bool neighbors_heard(std::size_t step) const {
    return !safety_ || step == 0 || !ranging(step - 1) || prepared_ == step || unheard(step - 1).empty();
  }

  /// Waits (bounded) for what inputs_complete asks, each input for its own timeout in turn, the first
  /// from the step's arrival (the main thread may see the step later: answer_latest); returns early when
  /// the receive thread has answered the step meanwhile.
  void wait_for_step_inputs(std::size_t step) {
    const Clock::time_point arrived = arrival_of(step);
    bool waited = false;
    const auto wait_for = [&](auto&& done, double timeout) {
      const Clock::time_point from = waited ? Clock::now() : arrived;
      waited = true;
      return wait_until(done, timeout, from);
    };
    if (!real_time() && !neighbors_heard(step) &&
        !wait_for([&] { return answered(step) || neighbors_heard(step); }, options_.reply_timeout)) {
      std::string names;
      for (const std::size_t j : unheard(step - 1)) {
        names += (names.empty() ? "" : ", ") + plan_.robots[j].name;
        neighbor_waited_[j] = false;
      }
      info("no state from " + names + " for t = " + format_time(times_.at(step - 1)) + " s within " +
           format_time(options_.reply_timeout) + " s: going on without waiting for it until it is heard again");
    }
    if (real_time() || answered(step)) return;
    const double t = times_.at(step);
    if (ranging(step) && !have_all_ranges(step) &&
        !wait_for([&] { return answered(step) || have_all_ranges(step); }, options_.reply_timeout)) {
      info("no UWB ranges" + std::string(uwb_buffer_.contains(step) ? " of every tag" : "") +
           " for t = " + format_time(t) + " s within " + format_time(options_.reply_timeout) + " s");
    }
    if (!broadcasting(step) || !parent_in_ || !wait_for_parent_ || answered(step) || have_parent_state(step)) return;
    const double timeout = options_.reply_timeout * static_cast<double>(std::max<std::size_t>(1, depth_));
    if (!wait_for([&] { return answered(step) || have_parent_state(step); }, timeout)) {
      info("no state from " + parent_ + " for t = " + format_time(t) + " s within " + format_time(timeout) +
           " s: going on without waiting for it until it is heard again");
      wait_for_parent_ = false;
    }
  }

  template <typename Predicate>
  bool wait_until(Predicate&& done, double timeout, Clock::time_point start = Clock::now()) {
    while (!stop_requested()) {
      poll();
      if (done()) return true;
      const double left = timeout - seconds_since(start);
      if (left <= 0.0) return false;
      wait_released(std::min(left, 0.05));
    }
    return false;
  }

  /// One step of the agent; `answer` publishes its outputs (the latest step only, when catching up).
  void process_step(std::size_t step, bool answer) {
    if (deferred_) flush(host_);
    if (prepared_ != step && !prepare_step(step)) return;
    prepared_.reset();
    const double t = times_.at(step);
    const WheelSpeeds wheels = joint_buffer_.at(step);
    // The parent's broadcasts up to this step, in time order; RobotAgent drops the implausible ones.
    const auto until = parent_buffer_.upper_bound(t + 0.25 * times_.dt());
    for (auto it = parent_buffer_.begin(); it != until; ++it) static_cast<void>(agent_->on_parent_state(it->second));
    parent_buffer_.erase(parent_buffer_.begin(), until);

    const AgentOutput output = agent_->act(t);
    last_step_ = step;
    last_step_time_ = t;
    report_status_change(output.status, t);
    // The command first: the robot's drivers wait for it, and every write before it is a send it waits for.
    // So are the other robots' of this process: the writes after the command wait for theirs.
    if (answer) {
      static_cast<void>(cmd_.write(make_twist(output.command)));
      if (awaited(host_, this)) {
        deferred_ = Deferred{step, t, output, wheels};
        host_.deferred.push_back(this);
        return;
      }
      if (!host_.deferred.empty()) flush(host_);
    }
    write_after_command(step, t, output, wheels, answer);
  }

  /// The step's writes after the command (the parent's state for the children, the neighbours' state,
  /// odometry, status), in that order; the status last, as the world waits for it.
  void write_after_command(std::size_t step, double t, const AgentOutput& output, const WheelSpeeds& wheels,
                           bool answer) {
    // Once per broadcast period, at its first step this node acts on: in lock step the broadcast step
    // itself; in real time the next one when that step's encoders were lost, so that a lost message does
    // not also silence this robot's broadcast for a period.
    if (!last_broadcast_period_ || step / broadcast_period_ != *last_broadcast_period_) {
      static_cast<void>(state_out_.write(make_frame_broadcast(agent_->broadcast(t))));
      last_broadcast_period_ = step / broadcast_period_;
    }
    if (ranging(step) && neighbor_out_) {
      own_state_ = {step, agent_->neighbor_state(t)};
      static_cast<void>(neighbor_out_->write(make_neighbor_state(own_state_->second)));
    }
    if (!answer) return;
    const Eigen::Vector2d body = body_velocity(wheels, scenario_.robot.wheel_base);
    static_cast<void>(odom_.write(make_odometry(t, name_, agent_->estimate(), agent_->estimate_covariance(), body,
                                                twist_variance_, odom_buffer_)));
    NodeStatus status;
    status.code = to_status_code(output.status);
    status.status = output.status;
    status.command = output.command;
    status.dropped_messages = static_cast<std::uint32_t>(dropped_total());
    status.safety = output.safety;
    status.safety_change = output.safety_change;
    static_cast<void>(status_.write(make_status(t, status)));
  }

  void write_deferred() {
    const Deferred held = *std::exchange(deferred_, std::nullopt);
    write_after_command(held.step, held.t, held.output, held.wheels, true);
  }

  /// The part of a step that needs no parent state: the agent's start, the neighbours' states, the
  /// encoders and the ranges, in the simulator's order. False when the robot cannot start yet (a rejoin
  /// without a UWB fix): the step is skipped.
  bool prepare_step(std::size_t step) {
    if (deferred_) flush(host_);
    const double t = times_.at(step);
    // Lock step: this ranging step's ranges. Real time: the newest not fused yet, fused once.
    std::vector<RangeMeasurement> step_ranges;
    const auto ranges = real_time() ? newest_ranges(step) : uwb_buffer_.find(step);
    const bool have_ranges = (real_time() || ranging(step)) && ranges != uwb_buffer_.end();
    if (have_ranges) step_ranges = ranges->second.ranges();
    if (have_ranges && real_time()) {
      last_ranges_step_ = ranges->first;
      uwb_buffer_.erase(uwb_buffer_.begin(), std::next(ranges));
    }
    if (!agent_) {
      // In real time the first steps' encoders may be lost: a node that was ready at the start still
      // starts where the plan puts its robot, which has not moved yet.
      if (step == 0 || (real_time() && ready_at_start_ && t <= scenario_.control.parent_timeout)) {
        agent_.emplace(agent_params_, name_, reference_, initial_poses(plan_).at(index_), parent_offset());
      } else {
        // Joining a run under way (a restart): wait for a UWB fix to know where the robot is.
        const double heading = reference_.reference(t).heading;
        const UwbFix fix =
            have_ranges ? round_fix(scenario_.uwb, scenario_.ekf.update, step_ranges, heading) : UwbFix{};
        if (fix.status != UwbStatus::ok) {
          parent_buffer_.erase(parent_buffer_.begin(), parent_buffer_.upper_bound(t + 0.25 * times_.dt()));
          neighbor_buffer_.erase(neighbor_buffer_.begin(), neighbor_buffer_.lower_bound(step));
          return false;
        }
        agent_.emplace(rejoin_params_, name_, reference_, Pose2{fix.position.x(), fix.position.y(), heading},
                       parent_offset());
        info("joined the run at t = " + format_time(t) + " s: position (" + format_time(fix.position.x()) + ", " +
             format_time(fix.position.y()) + ") from UWB, heading from the plan");
      }
    } else {
      // The neighbours' states of the last ranging step, heard before this step's encoders as in the simulator.
      hear_neighbors(step);
      if (last_step_time_ && *last_step_time_ < t) agent_->on_odometry(joint_buffer_.at(step), t - *last_step_time_);
    }
    if (have_ranges) static_cast<void>(agent_->on_ranges(step_ranges));
    prepared_ = step;
    return true;
  }

  /// Lock step, on the receive thread: the step's inputs are all in but the parent's state, the last to
  /// come (the parent acts on the same measurements first), and nothing older waits. Preparing the step
  /// then leaves only the control step for the parent's state to wait for.
  [[nodiscard]] bool worth_preparing(std::size_t step) const {
    return !real_time() && agent_ && prepared_ != step && joint_buffer_.size() == 1 && inputs_but_parent_complete(step);
  }

  /// The states heard of ranging steps before `step`, handed to the agent: of the robots within
  /// safety.sensing_radius of this robot's own broadcast of that step, the nearest kMaxSafetyNeighbors
  /// (keep_nearest, the simulator's rule). The buffered states of older steps are dropped.
  void hear_neighbors(std::size_t step) {
    const auto until = neighbor_buffer_.lower_bound(step);
    for (auto it = neighbor_buffer_.begin(); it != until; ++it) {
      if (!own_state_ || own_state_->first != it->first) continue;
      const NeighborState& own = own_state_->second;
      heard_.clear();
      for (const auto& [sender, state] : it->second)
        heard_.push_back({sender, std::hypot(state.pose.x - own.pose.x, state.pose.y - own.pose.y)});
      keep_nearest(heard_, scenario_.safety.sensing_radius);
      for (const HeardFrom& heard : heard_) agent_->on_neighbor_state(heard.id, it->second.at(heard.id));
    }
    neighbor_buffer_.erase(neighbor_buffer_.begin(), until);
  }

  [[nodiscard]] std::uint64_t dropped_total() const {
    return dropped_.total() + (agent_ ? agent_->dropped_messages() : 0);
  }

  void report_status_change(AgentStatus status, double t) {
    if (last_status_ && *last_status_ == status) return;
    if (status == AgentStatus::parent_lost) {
      info("no state from " + parent_ + " for more than " + format_time(scenario_.control.parent_timeout) +
           " s (t = " + format_time(t) + " s): braking to a stop within " + format_time(scenario_.control.max_decel) +
           " m/s^2 and holding");
    } else if (last_status_ == AgentStatus::parent_lost && status == AgentStatus::tracking) {
      info(parent_ + " is back (t = " + format_time(t) + " s): rejoining the formation");
    } else if (status == AgentStatus::holding) {
      info("the plan is over (t = " + format_time(t) + " s): holding at the goal");
    }
    last_status_ = status;
  }

  /// Logs what DDS discovery says about the peers this node needs.
  void watch_peers() {
    const std::uint32_t world = joints_.matched();
    if (world == 0 && world_matched_ > 0) {
      info("lost the world (no publisher on " + joints_.topic() + " any more)");
      world_lost_at_ = Clock::now();
    } else if (world > 0 && world_matched_ == 0 && world_lost_at_) {
      info("the world is back on " + joints_.topic());
      world_lost_at_.reset();
    }
    world_matched_ = world;
    if (world_lost_at_ && seconds_since(*world_lost_at_) > 2.0) world_gone_ = true;
    if (parent_in_) {
      const std::uint32_t parent = parent_in_->matched();
      if (parent == 0 && parent_matched_ > 0)
        info("lost " + parent_ + " (no publisher on " + parent_in_->topic() + ")");
      if (parent > 0 && parent_matched_ == 0 && parent_seen_) info(parent_ + " is back on " + parent_in_->topic());
      if (parent > 0) parent_seen_ = true;
      parent_matched_ = parent;
    }
    if (last_world_message_ && seconds_since(*last_world_message_) > 3.0 && !silence_reported_) {
      info("nothing from the world for 3 s (last step t = " + format_time(last_step_time_.value_or(0.0)) + " s)");
      silence_reported_ = true;
    } else if (last_world_message_ && seconds_since(*last_world_message_) < 1.0) {
      silence_reported_ = false;
    }
  }

  int finish(int code) {
    std::string detail;
    for (const auto& [what, count] : drops_by_topic_) detail += ", " + std::to_string(count) + " on " + what;
    info("dropped " + std::to_string(dropped_total()) + " messages" +
         (agent_ ? " (" + std::to_string(agent_->dropped_messages()) + " implausible leader states)" : std::string()) +
         detail);
    if (agent_ && parent_in_) {
      const GapReport& gaps = agent_->gaps();
      info("rode out " + std::to_string(gaps.count) + " gaps in " + parent_ + "'s state (" + format_time(gaps.total_s) +
           " s in all, the longest carried " + format_time(gaps.longest_s) + " s beyond " +
           format_time(agent_params_.parent_horizon()) + " s, uncertainty up to " +
           format_time(gaps.max_uncertainty_m) + " m)");
    }
    if (participant_.link()) {
      std::string counts;
      const auto add = [&](const auto& reader) {
        if (!reader.link()) return;
        counts += (counts.empty() ? "" : ", ") + reader.topic() + " " + std::to_string(reader.link()->lost()) + " of " +
                  std::to_string(reader.link()->samples());
      };
      add(joints_);
      add(uwb_);
      if (parent_in_) add(*parent_in_);
      info("emulated link: samples lost " +
           (counts.empty() ? "on none of this node's readers (--link topic)" : counts));
    }
    std::uint64_t other_run =
        joints_.other_run_samples() + uwb_.other_run_samples() + (parent_in_ ? parent_in_->other_run_samples() : 0);
    for (const NeighborIn& in : neighbor_in_) other_run += in.reader.other_run_samples();
    if (other_run > 0) {
      info("ignored " + std::to_string(other_run) + " messages of another run on domain " +
           std::to_string(options_.domain));
    }
    return code;
  }

  const Scenario& scenario_;
  const Plan& plan_;
  const AgentParams agent_params_;
  const AgentParams rejoin_params_;
  const PlanReference reference_;
  std::size_t index_;
  std::string name_;
  std::string parent_;
  std::size_t depth_;
  std::size_t followers_;
  NodeOptions options_;
  std::ostream& log_;
  StepTimes times_;
  std::size_t period_;
  std::size_t broadcast_period_;  ///< control steps from one of the parent's broadcasts to the next
  std::size_t tags_;  ///< UWB tags on the body (uwb.tags): one UwbRanges each per ranging step

  Host& host_;
  // The host's lock, held by this robot's main thread except while it waits (Host).
  std::unique_lock<std::mutex> held_{host_.mutex, std::defer_lock};
  bool closed_{false};   ///< run() is over: the listeners do nothing more
  bool started_{false};  ///< the run's first step has come
  bool dirty_{false};    ///< a write of this process delivered to one of its readers: settle acts on it
  struct Deferred {
    std::size_t step;
    double t;
    AgentOutput output;
    WheelSpeeds wheels;
  };
  std::optional<Deferred> deferred_;  ///< the writes after this step's command, held back (Host::deferred)

  Participant& participant_;
  Reader<JointStateMsg> joints_;
  Reader<UwbRangesMsg> uwb_;
  std::optional<Reader<FrameBroadcastMsg>> parent_in_;
  Writer<TwistMsg> cmd_;
  Writer<OdometryMsg> odom_;
  Writer<RobotStatusMsg> status_;
  Writer<FrameBroadcastMsg> state_out_;
  WaitSet waitset_;
  GuardCondition woken_;  ///< listening: triggered by the listeners for what they leave to the main thread
  bool safety_;           ///< the safety filter on, with neighbours to hear
  struct NeighborIn {
    std::size_t sender;  ///< the robot's index in the plan
    Reader<NeighborStateMsg> reader;
  };
  std::optional<Writer<NeighborStateMsg>> neighbor_out_;
  std::vector<NeighborIn> neighbor_in_;
  std::vector<bool> neighbor_waited_;  ///< per robot: waited for on the step after a ranging step
  std::map<std::size_t, std::map<std::size_t, NeighborState>> neighbor_buffer_;  ///< by ranging step, by sender
  std::optional<std::pair<std::size_t, NeighborState>> own_state_;  ///< this robot's last broadcast, by step
  std::vector<HeardFrom> heard_;
  OdometryBuffer odom_buffer_;
  Eigen::Vector2d twist_variance_;  // what the encoders' noise makes of (v, ω): the same every step

  std::optional<RobotAgent> agent_;
  std::map<std::size_t, WheelSpeeds> joint_buffer_;
  std::map<std::size_t, StepRanges> uwb_buffer_;  ///< by ranging step: one message per tag
  std::multimap<double, FrameBroadcast> parent_buffer_;
  std::optional<std::size_t> last_step_;
  std::optional<std::size_t> prepared_;          ///< the step prepare_step has done, waiting for its parent's state
  std::optional<std::size_t> last_ranges_step_;  ///< real time: the step of the last ranges fused
  std::optional<std::size_t> last_broadcast_period_;  ///< step / broadcast_period_ of the last broadcast
  bool ready_at_start_{false};                        ///< said READY before the run's first step arrived
  std::optional<double> last_step_time_;
  std::optional<std::pair<std::size_t, Clock::time_point>> newest_arrival_;  ///< the newest step's encoders, taken at
  std::optional<std::size_t> latest_world_step_;
  std::optional<AgentStatus> last_status_;
  bool wait_for_parent_{true};

  DropCounters dropped_;
  std::map<std::string, std::uint64_t> drops_by_topic_;
  std::uint32_t world_matched_{0};
  std::uint32_t parent_matched_{0};
  bool parent_seen_{false};
  bool world_gone_{false};
  bool silence_reported_{false};
  std::optional<Clock::time_point> world_lost_at_;
  std::optional<Clock::time_point> last_world_message_;
};

}  // namespace

int run_robots(const Scenario& scenario, const Plan& plan, const std::vector<std::string>& robots, Role role,
               const NodeOptions& options, std::ostream& log) {
  if (role == Role::world) throw ParameterError("role", "the world is not a robot");
  if (robots.empty()) throw ParameterError("--robot", "a follower node needs the name of its robot");
  std::vector<std::size_t> indices;
  for (const std::string& robot : robots) {
    const std::optional<std::size_t> found = plan.index_of(robot);
    if (!found) {
      std::string names;
      for (const RobotPlan& r : plan.robots) names += (names.empty() ? "" : ", ") + r.name;
      throw ParameterError("--robot", "\"" + robot + "\" is not a robot of this scenario (robots: " + names + ")");
    }
    require_ros_name(robot, "--robot");
    if (std::find(indices.begin(), indices.end(), *found) != indices.end())
      throw ParameterError("--robot", "\"" + robot + "\" is named twice");
    if (role == Role::leader && *found != 0) {
      throw ParameterError("--robot", "\"" + robot + "\" is a follower; the formation's leader is \"" +
                                          plan.robots.front().name + "\" (`node leader` runs it alone)");
    }
    if (role == Role::follower && *found == 0) {
      throw ParameterError("--robot", "\"" + robot + "\" is the formation's leader: run it as `node leader`");
    }
    indices.push_back(*found);
  }
  // The emulated link's schedule of held samples is its participant's, kept by one robot's waits.
  if (indices.size() > 1 && options.link.enabled()) {
    throw ParameterError("--link", "emulates the link of a process of one robot; give --robot one robot (" +
                                       std::to_string(indices.size()) + " given)");
  }
  Participant participant(options.domain, options.run_id, options.link);
  // The robots read each other's topics (a child its parent's state, the neighbours' states).
  if (indices.size() > 1) participant.hear_itself();
  Host host;
  std::vector<std::unique_ptr<RobotNode>> nodes;
  for (const std::size_t index : indices) {
    nodes.push_back(std::make_unique<RobotNode>(scenario, plan, index, options, participant, host, log));
    host.robots.push_back(nodes.back().get());
  }
  std::vector<int> codes(nodes.size(), kExitFailed);
  std::vector<std::exception_ptr> errors(nodes.size());
  const auto run_one = [&](std::size_t i) {
    try {
      codes[i] = nodes[i]->run();
    } catch (...) {
      errors[i] = std::current_exception();
      request_stop();  // the others end too, as they would with the process
    }
  };
  std::vector<std::thread> threads;
  for (std::size_t i = 1; i < nodes.size(); ++i) threads.emplace_back(run_one, i);
  run_one(0);
  for (std::thread& thread : threads) thread.join();
  {
    const std::lock_guard lock(host.mutex);
    host.closed = true;  // before the robots go: a listener still running finds them all
  }
  for (const std::exception_ptr& error : errors) {
    if (error) std::rethrow_exception(error);
  }
  // One robot failing fails the process; else one stopped stops it.
  if (std::find(codes.begin(), codes.end(), kExitFailed) != codes.end()) return kExitFailed;
  if (std::find(codes.begin(), codes.end(), kExitStopped) != codes.end()) return kExitStopped;
  return kExitOk;
}

}  // namespace formation::dds
