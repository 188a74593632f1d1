// The world's process: every robot's body, motors, encoders and UWB tags (World), driven in lock-step
// with the robot nodes. Each step goes, as it happens, to the run session of the single-process
// simulator (the same observers: the same files and metrics, streamed, so that the world's memory does
// not grow with the run's duration), and with --record to the recorder of every topic (it publishes
// the measurements and the clock, and reads every robot's answers and leader state).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <span>
#include <sstream>
#include <thread>

#include "formation/core/kinematics.hpp"
#include "formation/dds/entities.hpp"
#include "formation/dds/messages.hpp"
#include "formation/dds/nodes.hpp"
#include "formation/dds/recording.hpp"
#include "formation/io/run_files.hpp"
#include "formation/io/run_output.hpp"
#include "formation/localization/localizer.hpp"
#include "formation/report/run_session.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/simulator.hpp"
#include "formation/sim/world.hpp"

namespace formation::dds {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

std::string fixed(double value, int digits = 2) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(digits);
  out << value;
  return out.str();
}

bool same(const VelocityCommand& a, const VelocityCommand& b) { return a.v == b.v && a.omega == b.omega; }

/// What the world knows about one robot's node.
struct Link {
  Link(Participant& participant, std::string robot, std::size_t tree_depth)
      : name(std::move(robot)),
        depth(tree_depth),
        joints(participant, topic_name(name, RobotTopic::joint_states), QosProfile::ros_default),
        uwb(participant, topic_name(name, RobotTopic::uwb_ranges), QosProfile::ros_default),
        cmd(participant, topic_name(name, RobotTopic::cmd_vel), QosProfile::latest_state),
        odom(participant, topic_name(name, RobotTopic::odom), QosProfile::latest_state),
        status(participant, topic_name(name, RobotTopic::status), QosProfile::latest_state) {}

  std::string name;
  std::size_t depth{0};
  Writer<JointStateMsg> joints;
  Writer<UwbRangesMsg> uwb;
  Reader<TwistMsg> cmd;
  Reader<OdometryMsg> odom;
  Reader<RobotStatusMsg> status;
  std::optional<Reader<FrameBroadcastMsg>> state;  ///< read only to record it
  JointStateBuffer joint_buffer;
  UwbRangesBuffer uwb_buffer;

  /// Messages on this robot's topics from the processes of another run on the domain, not used.
  [[nodiscard]] std::uint64_t other_run_messages() const {
    return cmd.other_run_samples() + odom.other_run_samples() + status.other_run_samples() +
           (state ? state->other_run_samples() : 0);
  }

  bool ready{false};                       ///< said READY before the run started
  bool live{false};                        ///< answered recently: the world waits for its answers
  std::optional<std::size_t> status_step;  ///< the last step it answered
  std::optional<std::size_t> odom_step;
  NodeStatus last_status;
  std::vector<VelocityCommand> fresh_commands;  ///< received on cmd_vel since the last step
  VelocityCommand applied;
  double last_command_time{0.0};
  bool braking{false};  ///< no command for the timeout: the driver brakes to a stop
  Pose2 estimate;
  WheelSpeeds encoders;                  ///< what the world published on joint_states this step
  std::vector<RangeMeasurement> ranges;  ///< its tags' ranges of the last ranging step
  FixSample fix;                         ///< the fix its node takes from them
  DropCounters dropped;                  ///< messages from this robot's topics that the world dropped
  std::uint64_t answers{0};
  std::uint64_t missed{0};
  std::uint32_t status_matched{0};

  [[nodiscard]] bool answered(std::size_t step) const {
    if (status_step != step || odom_step != step) return false;
    for (const VelocityCommand& command : fresh_commands) {
      if (same(command, last_status.command)) return true;
    }
    return false;
  }
};

class WorldNode {
 public:
  WorldNode(const io::ScenarioFile& file, const Plan& plan, const NodeOptions& options, std::ostream& log)
      : file_(file),
        scenario_(file.scenario),
        plan_(plan),
        options_(options),
        log_(log),
        starts_(initial_poses(plan)),
        names_(robot_names(plan)),
        world_(scenario_, names_, starts_),
        times_(sample_times(run_duration(scenario_, plan), scenario_.sim.dt), scenario_.sim.dt),
        period_(ranging_period(scenario_)),
        tags_(scenario_.uwb.body_tags().size()),
        participant_(options.domain, options.run_id, options.link),
        clock_(participant_, std::string(kClockTopic), QosProfile::ros_clock),
        waitset_(participant_) {
    links_.reserve(names_.size());
    for (std::size_t i = 0; i < names_.size(); ++i) {
      Link link(participant_, names_[i], plan.depth_of(i));
      link.estimate = starts_[i];
      link.last_status.status = i == 0 ? AgentStatus::tracking : AgentStatus::waiting_for_parent;
      if (!options.record.empty()) {
        link.state.emplace(participant_, topic_name(names_[i], RobotTopic::frame_broadcast), QosProfile::ros_default);
      }
      links_.push_back(std::move(link));
    }
    if (!options.record.empty()) {
      record_file_.emplace(options.record);
      recorder_.emplace(record_file_->path(), scenario_, plan);
    }
    // The outputs as `formation run` streams them: plan.json and plan.csv now, robots.csv row by row.
    // With no files to write, the metrics alone.
    if (!options.out_dir.empty()) {
      stage_ = io::open_output_stage(options.out_dir);
      session_.emplace(file_, plan, *stage_, false);
      observer_ = &*session_;
    } else {
      metrics_.emplace(scenario_, plan);
      observer_ = &*metrics_;
    }
    samples_.resize(links_.size());
    for (const Link& link : links_) {
      waitset_.attach(link.cmd.condition());
      waitset_.attach(link.odom.condition());
      waitset_.attach(link.status.condition());
    }
    participant_.announce_node("world");  // `ros2 node list` shows /world
  }

  int run() {
    info("started: " + std::to_string(links_.size()) + " robots, domain " + std::to_string(options_.domain) + ", " +
         std::to_string(times_.size()) + " steps of " + fixed(times_.dt(), 3) + " s (" +
         fixed(times_.at(times_.size() - 1), 1) + " s simulated)" +
         (options_.rate > 0.0 ? ", paced at " + fixed(options_.rate, 1) + "x real time" : ""));
    if (participant_.link()) info("emulated link (test only): " + to_string(*participant_.link()));
    if (!wait_for_nodes()) return finish_stopped();
    const Clock::time_point start = Clock::now();
    start_ = start;
    const std::size_t progress_every = std::max<std::size_t>(1, times_.size() / 20);
    for (std::size_t k = 0; k < times_.size(); ++k) {
      const double t = times_.at(k);
      if (options_.rate > 0.0) std::this_thread::sleep_until(wall_time_of(t));
      publish_measurements(k);
      if (!collect_answers(k)) return finish_stopped();
      apply_commands(k);
      observe(k);
      if (k + 1 < times_.size()) world_.advance(t);
      if (k % progress_every == 0 || k + 1 == times_.size()) {
        const double elapsed = seconds_since(start);
        info("progress: t = " + fixed(t, 1) + " / " + fixed(times_.at(times_.size() - 1), 1) + " s (" +
             std::to_string(static_cast<int>(
                 std::lround(100.0 * static_cast<double>(k + 1) / static_cast<double>(times_.size())))) +
             "%), " + fixed(elapsed > 0.0 ? t / elapsed : 0.0, 1) + "x real time");
      }
    }
    wall_time_ = seconds_since(start);
    return finish();
  }

 private:
  static std::vector<std::string> robot_names(const Plan& plan) {
    require_ros_names(plan);
    std::vector<std::string> names;
    for (const RobotPlan& robot : plan.robots) names.push_back(robot.name);
    return names;
  }

  void info(const std::string& text) { log_line(log_, "world: " + text); }

  /// --rate > 0: when the step at simulated time t is due on the wall clock.
  [[nodiscard]] Clock::time_point wall_time_of(double t) const {
    return start_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(t / options_.rate));
  }

  void event(double t, const std::string& robot, const std::string& what, const std::string& text) {
    events_.push_back({{"t", t}, {"robot", robot}, {"event", what}});
    info(robot + ": " + text);
  }

  bool writers_matched(const Link& link) const {
    return link.joints.matched() > 0 && link.uwb.matched() > 0 && link.cmd.matched() > 0 && link.odom.matched() > 0 &&
           link.status.matched() > 0 && (!link.state || link.state->matched() > 0);
  }

  /// Waits for every node's READY (and for the world's own endpoints to see it), at most start_timeout.
  bool wait_for_nodes() {
    const Clock::time_point start = Clock::now();
    double next_report = 5.0;
    while (!stop_requested()) {
      poll(std::nullopt);
      std::string missing;
      for (const Link& link : links_) {
        if (!(link.ready && writers_matched(link))) missing += (missing.empty() ? "" : ", ") + link.name;
      }
      if (missing.empty()) {
        info("every robot's node is ready");
        for (Link& link : links_) link.live = true;
        return true;
      }
      const double waited = seconds_since(start);
      if (waited > options_.start_timeout) {
        info("starting without " + missing + " (not ready after " + fixed(options_.start_timeout, 0) +
             " s): they get no command until their nodes answer");
        for (Link& link : links_) link.live = link.ready && writers_matched(link);
        return true;
      }
      if (waited > next_report) {
        info("waiting for the nodes of " + missing);
        next_report += 5.0;
      }
      static_cast<void>(waitset_.wait(0.05));
    }
    return false;
  }

  /// Step k's encoders (from step 1: the simulator integrates odometry from the second step), the
  /// ranges on a ranging step, then the clock.
  void publish_measurements(std::size_t k) {
    const double t = times_.at(k);
    const double radius = scenario_.motor.nominal.wheel_radius;
    for (std::size_t i = 0; i < links_.size(); ++i) {
      Link& link = links_[i];
      link.encoders = k > 0 ? world_.odometry(i) : world_.body(i).wheels;
      const JointStateMsg msg = make_joint_state(t, link.encoders, radius, link.joint_buffer);
      static_cast<void>(link.joints.write(msg));
      if (recorder_) static_cast<void>(recorder_->write(i, RecordedTopic::joint_states, t, msg));
    }
    if (k % period_ == 0) {
      for (std::size_t i = 0; i < links_.size(); ++i) {
        const std::vector<RangeMeasurement>& ranges = links_[i].ranges = world_.ranges(i, t);
        links_[i].fix = fix_sample(i, k, ranges);
        // One message per tag, in tag order (World::ranges measures them tag by tag), as `run --record` writes them.
        auto first = ranges.cbegin();
        for (std::size_t tag = 0; tag < tags_; ++tag) {
          const auto end = std::find_if(first, ranges.cend(), [&](const RangeMeasurement& r) { return r.tag > tag; });
          const UwbRangesMsg msg = make_uwb_ranges(t, names_[i], std::span(first, end), links_[i].uwb_buffer, tag);
          static_cast<void>(links_[i].uwb.write(msg));
          if (recorder_) static_cast<void>(recorder_->write(i, RecordedTopic::uwb_ranges, t, msg));
          first = end;
        }
      }
    }
    static_cast<void>(clock_.write(make_clock(t)));
    if (recorder_) static_cast<void>(recorder_->write_clock(t));
  }

  /// The fix robot i's node takes from step k's ranges (RobotAgent::on_ranges), for the UWB metrics: its
  /// lever arms turn with the heading the node's filter has then, its last estimate (the answer to the
  /// step before) moved by this step's encoders.
  FixSample fix_sample(std::size_t i, std::size_t k, std::span<const RangeMeasurement> ranges) const {
    const Link& link = links_[i];
    Eigen::Vector3d pose(link.estimate.x, link.estimate.y, link.estimate.heading);
    if (k > 0) {
      const Eigen::Vector2d body = body_velocity(link.encoders, scenario_.robot.wheel_base);
      pose = unicycle_arc_step(pose, body.x(), body.y(), times_.at(k) - times_.at(k - 1)).pose;
    }
    const UwbFix fix = round_fix(scenario_.uwb, scenario_.ekf.update, ranges, pose.z());
    const Pose2& truth = world_.body(i).pose;
    return {times_.at(k), fix.status, fix.position, {truth.x, truth.y}};
  }

  /// Takes every message from the robots' topics; `step` is the step being collected (none before
  /// the run starts).
  void poll(std::optional<std::size_t> step) {
    const double wheel_base = scenario_.robot.wheel_base;
    const double max_wheel = scenario_.robot.max_wheel_speed;
    for (std::size_t i = 0; i < links_.size(); ++i) {
      Link& link = links_[i];
      if (link.state) {
        link.state->take_each([&](const FrameBroadcastMsg& msg) {
          record_received(i, RecordedTopic::frame_broadcast, step, &msg.header, msg);
        });
      }
      link.status.take_each([&](const RobotStatusMsg& msg) {
        if (msg.status != kStatusReady) record_received(i, RecordedTopic::status, step, &msg.header, msg);
        const auto checked = check_status(msg);
        if (!checked.ok()) return drop(link, link.status.topic(), checked.reason);
        if (checked.value.value.code == kStatusReady) {
          link.ready = true;
          return;
        }
        const std::optional<std::size_t> answered = times_.index_of(checked.value.t);
        if (!answered || (step && *answered > *step))
          return drop(link, link.status.topic(), answered ? DropReason::future : DropReason::malformed);
        if (link.status_step && *answered <= *link.status_step)
          return drop(link, link.status.topic(), DropReason::stale);
        link.status_step = answered;
        link.last_status = checked.value.value;
      });
      link.cmd.take_each([&](const TwistMsg& msg) {
        record_received(i, RecordedTopic::cmd_vel, step, nullptr, msg);
        const auto checked = check_twist(msg, wheel_base, max_wheel);
        if (!checked.ok()) return drop(link, link.cmd.topic(), checked.reason);
        link.fresh_commands.push_back(checked.value);
      });
      link.odom.take_each([&](const OdometryMsg& msg) {
        record_received(i, RecordedTopic::odom, step, &msg.header, msg);
        const auto checked = check_odometry(msg);
        if (!checked.ok()) return drop(link, link.odom.topic(), checked.reason);
        const std::optional<std::size_t> answered = times_.index_of(checked.value.t);
        if (!answered || (step && *answered > *step))
          return drop(link, link.odom.topic(), answered ? DropReason::future : DropReason::malformed);
        if (link.odom_step && *answered <= *link.odom_step) return drop(link, link.odom.topic(), DropReason::stale);
        link.odom_step = answered;
        link.estimate = checked.value.value;
      });
      const std::uint32_t matched = link.status.matched();
      if (matched == 0 && link.status_matched > 0)
        info(link.name + ": its node is gone (no publisher on " + link.status.topic() + ")");
      link.status_matched = matched;
    }
  }

  /// A message received during the run, recorded at its stamp (a Twist has none: the step being
  /// collected when it arrives).
  template <typename T>
  void record_received(std::size_t robot, RecordedTopic topic, std::optional<std::size_t> step,
                       const std_msgs_msg_dds__Header_* header, const T& msg) {
    if (!recorder_ || !step) return;
    if (header != nullptr && from_ros_time(header->stamp)) {
      static_cast<void>(recorder_->write(robot, topic, header->stamp, msg));
    } else {
      static_cast<void>(recorder_->write(robot, topic, times_.at(*step), msg));
    }
  }

  void drop(Link& link, const std::string& topic, DropReason reason) {
    if (link.dropped.count(reason) == 0) {
      info("dropped a message on " + topic + ": " + to_string(reason) + " (counting further ones)");
    }
    link.dropped.record(reason);
  }

  /// Waits until every live node has answered step k, or until the reply timeout (lock step) or the
  /// next step's time (real time). False when stopped.
  bool collect_answers(std::size_t k) {
    std::size_t depth = 0;
    for (const Link& link : links_) {
      if (link.live) depth = std::max(depth, link.depth);
    }
    // A margin for a loaded machine, no more than one reply timeout: a short timeout bounds each step's
    // wait, which is what a lock-step run under loss pays for every message lost.
    const double timeout =
        options_.reply_timeout * static_cast<double>(depth + 1) + std::min(0.25, options_.reply_timeout);
    const bool real_time = options_.rate > 0.0;
    const Clock::time_point start = Clock::now();
    const Clock::time_point next_step = real_time ? wall_time_of(times_.at(k) + times_.dt()) : start;
    for (;;) {
      if (stop_requested()) return false;
      poll(k);
      bool all = true;
      for (const Link& link : links_) all = all && (!link.live || link.answered(k));
      if (all) break;
      const double left = real_time ? std::chrono::duration<double>(next_step - Clock::now()).count()
                                    : timeout - seconds_since(start);
      if (left <= 0.0) break;
      static_cast<void>(waitset_.wait(std::min(left, 0.05)));
    }
    const double t = times_.at(k);
    for (Link& link : links_) {
      const bool answered = link.status_step == k;
      // A node that answers this step or the one before is back in step: wait for it from now on.
      const bool recent = link.status_step && *link.status_step + 1 >= k && link.odom_step == link.status_step;
      if (real_time) {
        // In real time an answer may come late or not at all: a node is lost only when nothing of it has
        // come for the failsafe's timeout, and back with its next answer.
        const double silent = link.status_step ? t - times_.at(*link.status_step) : t;
        if (link.live && silent > scenario_.control.parent_timeout) {
          link.live = false;
          event(t, link.name, "lost",
                "no answer for more than " + fixed(scenario_.control.parent_timeout) + " s (t = " + fixed(t) + " s)");
        } else if (!link.live && silent <= scenario_.control.parent_timeout) {
          link.live = true;
          event(t, link.name, "rejoined", "its node answers again (t = " + fixed(t) + " s)");
        }
        ++(answered ? link.answers : link.missed);
        continue;
      }
      if (link.live && !answered) {
        link.live = false;
        event(t, link.name, "lost",
              "no answer for t = " + fixed(t) + " s within " + fixed(timeout) +
                  " s: going on without it (its robot gets no command)");
      } else if (!link.live && (answered || recent)) {
        link.live = true;
        event(t, link.name, "rejoined", "its node answers again (t = " + fixed(t) + " s)");
      }
      if (answered) {
        ++link.answers;
      } else {
        ++link.missed;
      }
    }
    return true;
  }

  /// The drivers' setpoints: the command each node answered, or the latest one received; a robot
  /// without a command for control.leader_timeout brakes to a stop within control.max_decel.
  void apply_commands(std::size_t k) {
    const double t = times_.at(k);
    const ControlParams& control = scenario_.control;
    for (std::size_t i = 0; i < links_.size(); ++i) {
      Link& link = links_[i];
      std::optional<VelocityCommand> command;
      if (link.answered(k)) {
        command = link.last_status.command;
      } else if (!link.fresh_commands.empty()) {
        command = link.fresh_commands.back();
      }
      link.fresh_commands.clear();
      if (command) {
        if (link.braking) event(t, link.name, "commanded", "commands again (t = " + fixed(t) + " s)");
        link.applied = *command;
        link.last_command_time = t;
        link.braking = false;
      } else if (t - link.last_command_time > control.parent_timeout) {
        if (!link.braking) {
          event(t, link.name, "stopping",
                "no command for more than " + fixed(control.parent_timeout) + " s (t = " + fixed(t) +
                    " s): braking to a stop");
        }
        link.braking = true;
        const double speed = std::abs(link.applied.v);
        const double slower = std::max(0.0, speed - control.max_decel * times_.dt());
        const double scale = speed > 0.0 ? slower / speed : 0.0;
        link.applied = {link.applied.v * scale, link.applied.omega * scale};
      }
      world_.set_command(i, link.applied);
    }
  }

  /// Step k as the simulator hands it to its observers: what each robot measured and, on a ranging step,
  /// the fix its node takes, robot by robot; then every robot's true state before the world steps and
  /// what its node reports.
  void observe(std::size_t k) {
    const double t = times_.at(k);
    const bool ranging = k % period_ == 0;
    for (std::size_t i = 0; i < links_.size(); ++i) {
      observer_->on_measurements(
          i, t, k > 0 ? std::optional(links_[i].encoders) : std::nullopt,
          ranging ? std::span<const RangeMeasurement>(links_[i].ranges) : std::span<const RangeMeasurement>());
    }
    for (std::size_t i = 0; i < links_.size(); ++i) {
      const Link& link = links_[i];
      const RobotBody& body = world_.body(i);
      if (ranging) observer_->on_fix(i, link.fix);
      // The look-ahead point stays on the robot; what its safety filter did is what its node answered.
      const bool answered = link.status_step == k;
      samples_[i] = {reference_at(plan_, i, t),
                     body.pose,
                     body.v,
                     body.omega,
                     body.wheels,
                     link.estimate,
                     link.applied,
                     link.last_status.status,
                     std::nullopt,
                     answered ? link.last_status.safety : SafetyAction::none,
                     answered ? link.last_status.safety_change : VelocityCommand{}};
    }
    observer_->on_step(k, t, samples_);
    if (recorder_) {
      references_.clear();
      for (const RobotSample& sample : samples_) references_.push_back(sample.reference);
      static_cast<void>(recorder_->write_references(t, references_));
    }
  }

  nlohmann::json dds_report() const {
    nlohmann::json robots = nlohmann::json::array();
    for (const Link& link : links_) {
      robots.push_back({{"name", link.name},
                        {"answered_steps", link.answers},
                        {"missed_steps", link.missed},
                        {"node_dropped_messages", link.last_status.dropped_messages},
                        {"world_dropped_messages", link.dropped.to_json()},
                        {"other_run_messages", link.other_run_messages()}});
    }
    return {{"domain", options_.domain},
            {"run_id", options_.run_id},
            {"steps", times_.size()},
            {"wall_time_s", wall_time_},
            {"real_time_factor", wall_time_ > 0.0 ? times_.at(times_.size() - 1) / wall_time_ : 0.0},
            {"reply_timeout_s", options_.reply_timeout},
            {"rate", options_.rate},
            {"link", options_.link.enabled() ? nlohmann::json(to_string(options_.link)) : nlohmann::json()},
            {"robots", robots},
            {"events", events_}};
  }

  int finish() {
    if (recorder_) {
      poll(times_.size() - 1);  // what the nodes sent with their last answers
      recorder_->close();
      info("recorded " + std::to_string(recorder_->messages()) + " messages into " + options_.record.string() +
           (recorder_->failed() > 0 ? " (" + std::to_string(recorder_->failed()) + " could not be written)" : ""));
    }
    const RunSummary summary = session_ ? session_->finish() : metrics_->summary();
    info("run: " + fixed(summary.duration_s, 3) + " s simulated in " + fixed(wall_time_, 1) + " s");
    std::istringstream printed([&] {
      std::ostringstream text;
      io::print_run_summary(summary, text);
      return text.str();
    }());
    for (std::string line; std::getline(printed, line);) info(line);
    for (const Link& link : links_) {
      info("  " + link.name + ": answered " + std::to_string(link.answers) + " steps, missed " +
           std::to_string(link.missed) + "; the node dropped " + std::to_string(link.last_status.dropped_messages) +
           " messages, the world " + std::to_string(link.dropped.total()) + " of its messages");
      if (link.other_run_messages() > 0) {
        info("  " + link.name + ": ignored " + std::to_string(link.other_run_messages()) +
             " messages of another run on domain " + std::to_string(options_.domain));
      }
    }
    if (session_) {
      static_cast<void>(
          stage_->write(session_->files(options_.write_report ? std::optional(options_.title) : std::nullopt,
                                        {{"dds.json", dds_report().dump(2) + "\n"}})));
      stage_->commit();
      info("wrote " + io::path_list(stage_->files()));
    }
    // The recording is put in place last, when every file of the run is: all or nothing.
    if (record_file_) record_file_->commit();
    return kExitOk;
  }

  int finish_stopped() {
    info("stopped before the end of the run; no files written");
    return kExitStopped;
  }

  const io::ScenarioFile& file_;  ///< the scenario and its output keys, for the run's files
  const Scenario& scenario_;
  const Plan& plan_;
  NodeOptions options_;
  std::ostream& log_;
  std::vector<Pose2> starts_;
  std::vector<std::string> names_;
  World world_;
  StepTimes times_;
  std::size_t period_;
  std::size_t tags_;  ///< UWB tags on each body (uwb.tags)
  Participant participant_;
  Writer<ClockMsg> clock_;
  WaitSet waitset_;
  std::optional<io::StagedFile> record_file_;  ///< declared before the recorder, which writes into it
  std::optional<Recorder> recorder_;
  std::unique_ptr<io::OutputStage> stage_;     ///< --out, declared before the session, which streams into it
  std::optional<report::RunSession> session_;  ///< with --out: the run's files
  std::optional<RunMetrics> metrics_;          ///< without: the summary alone
  RunObserver* observer_{nullptr};             ///< the one of them there is
  std::vector<RobotSample> samples_;           ///< the step's, robot by robot
  std::vector<ReferenceState> references_;     ///< the step's, for the recording
  std::vector<Link> links_;
  nlohmann::json events_ = nlohmann::json::array();
  double wall_time_{0.0};
  Clock::time_point start_;  ///< the wall time of the run's first step
};

}  // namespace

int run_world(const io::ScenarioFile& file, const Plan& plan, const NodeOptions& options, std::ostream& log) {
  // The same refusal as `formation run`: a plan that breaks a limit is not run unless asked for.
  require_drivable(plan, options.allow_infeasible);
  require_runnable(file.scenario, plan);
  WorldNode node(file, plan, options, log);
  return node.run();
}

}  // namespace formation::dds
