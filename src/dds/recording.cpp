#include "formation/dds/recording.hpp"

#include <dds/ddsi/ddsi_cdrstream.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string_view>

#include "formation/core/validation.hpp"
#include "formation/dds/message_definitions.hpp"
#include "formation/planning/trajectory.hpp"

namespace formation::dds {

namespace {

constexpr std::uint32_t kXcdr1 = 1;  // CDR_ENC_VERSION_1: what rmw_cyclonedds puts on the wire
constexpr std::string_view kMapFrame = "map";

struct TopicInfo {
  std::string_view type;    ///< the ROS 2 type
  std::string_view suffix;  ///< /<robot>/<suffix>
  QosProfile qos;
  bool latched;  ///< published once (the plan's path): offered transient local, as a latched topic is
};

// Indexed like RecordedTopic.
constexpr std::array<TopicInfo, 8> kTopicInfo{{
    {"sensor_msgs/msg/JointState", "joint_states", QosProfile::ros_default, false},
    {"formation_msgs/msg/UwbRanges", "uwb/ranges", QosProfile::ros_default, false},
    {"formation_msgs/msg/LeaderState", "leader_state", QosProfile::ros_default, false},
    {"geometry_msgs/msg/Twist", "cmd_vel", QosProfile::ros_default, false},
    {"nav_msgs/msg/Odometry", "odom", QosProfile::ros_default, false},
    {"formation_msgs/msg/RobotStatus", "status", QosProfile::ros_default, false},
    {"nav_msgs/msg/Path", "reference", QosProfile::ros_default, true},
    {"geometry_msgs/msg/PoseStamped", "reference_pose", QosProfile::ros_default, false},
}};
constexpr std::string_view kClockType = "rosgraph_msgs/msg/Clock";

/// rosbag2's offered_qos_profiles (rosbag2_transport's YAML of rmw_qos_profile_t, as Humble writes it:
/// enums as numbers, unset durations as RMW_DURATION_INFINITE).
std::string qos_yaml(QosProfile profile, bool latched) {
  const bool clock = profile == QosProfile::ros_clock;
  const std::string infinite = "\n    sec: 9223372036\n    nsec: 854775807";
  return std::string("- history: 1\n  depth: ") + (clock || latched ? "1" : "10") +
         "\n  reliability: " + (clock ? "2" : "1") + "\n  durability: " + (latched ? "1" : "2") +
         "\n  deadline:" + infinite + "\n  lifespan:" + infinite +
         "\n  liveliness: 1\n  liveliness_lease_duration:" + infinite + "\n  avoid_ros_namespace_conventions: false";
}

// MCAP times are unsigned nanoseconds: a time before 0 is recorded at 0.
std::uint64_t nanoseconds(const TimeMsg& time) noexcept {
  return time.sec < 0 ? 0 : static_cast<std::uint64_t>(time.sec) * 1'000'000'000ULL + time.nanosec;
}

std_msgs_msg_dds__Header_ map_header(double t) noexcept {
  std_msgs_msg_dds__Header_ header{};
  header.stamp = to_ros_time(t);
  header.frame_id = const_cast<char*>(kMapFrame.data());  // the C type is not const-correct; it is only read
  return header;
}

PoseStampedMsg pose_stamped(const ReferenceState& reference) noexcept {
  PoseStampedMsg msg{};
  msg.header = map_header(reference.t);
  msg.pose.position = {reference.x, reference.y, 0.0};
  msg.pose.orientation = yaw_to_quaternion(reference.heading);
  return msg;
}

std::size_t step_count(const Scenario& scenario, double run_end) { return TimeGrid(run_end, scenario.sim.dt).size(); }

// Refuses an estimate over the budget.
void require_within(const RecordEstimate& planned) {
  if (planned.messages > kMaxRecordMessages) {
    throw ParameterError("--record", "the run would record " + std::to_string(planned.messages) +
                                         " messages, more than the limit of " + std::to_string(kMaxRecordMessages) +
                                         " (fewer robots, a shorter run or a larger sim.dt)");
  }
  if (planned.bytes > kMaxRecordBytes) {
    throw ParameterError("--record", "the run would record about " + std::to_string(planned.bytes >> 20U) +
                                         " MiB of messages, more than the limit of " +
                                         std::to_string(kMaxRecordBytes >> 20U) +
                                         " MiB (fewer robots, a shorter run or a larger sim.dt)");
  }
}

/// The steps of the reference path: every `stride`-th and the last, at most kMaxReferencePoses.
std::vector<std::size_t> path_steps(std::size_t steps) {
  std::vector<std::size_t> out;
  if (steps == 0) return out;
  const std::size_t last = steps - 1;
  const std::size_t stride = std::max<std::size_t>(1, (last + kMaxReferencePoses - 3) / (kMaxReferencePoses - 2));
  for (std::size_t k = 0; k <= last; k += stride) out.push_back(k);
  if (out.back() != last) out.push_back(last);
  return out;
}

template <typename T>
std::uint64_t size_of(const T& sample) {
  return serialize(&sample, Descriptor<T>::get()).size();
}

}  // namespace

std::vector<unsigned char> serialize(const void* sample, const dds_topic_descriptor_t* descriptor) {
  dds_ostreamLE_t os;
  dds_ostreamLE_init(&os, 0, kXcdr1);
  static_cast<void>(dds_stream_writeLE(&os, static_cast<const char*>(sample), descriptor->m_ops));
  const std::uint32_t body = os.x.m_index;
  const std::uint32_t padding = (4U - body % 4U) % 4U;
  // CDR_LE, and the options' last two bits the count of padding bytes at the end (XTypes 7.6.3.1.2).
  std::vector<unsigned char> bytes(4 + body + padding, 0);
  bytes[1] = 0x01;
  bytes[3] = static_cast<unsigned char>(padding);
  if (body > 0) std::memcpy(bytes.data() + 4, os.x.m_buffer, body);
  dds_ostreamLE_fini(&os);
  return bytes;
}

RecordEstimate Recorder::estimate(const Scenario& scenario, const Plan& plan) {
  return estimate(scenario, plan.robots.size(), run_duration(scenario, plan));
}

RecordEstimate Recorder::estimate(const Scenario& scenario, std::size_t robot_count, double run_end) {
  const std::uint64_t steps = step_count(scenario, run_end);
  const std::uint64_t period = ranging_period(scenario);
  const std::uint64_t ranging = (steps + period - 1) / period;
  const std::uint64_t every = broadcast_period(scenario);
  const std::uint64_t broadcasts = (steps + every - 1) / every;
  const std::uint64_t robots = robot_count;
  const std::uint64_t tags = scenario.uwb.body_tags().size();
  const std::string name(kMaxRobotNameLength, 'r');

  JointStateBuffer joints;
  UwbRangesBuffer uwb;
  OdometryBuffer odom;
  std::vector<RangeMeasurement> ranges(scenario.uwb.anchors.size());
  const std::uint64_t per_step_robot = size_of(make_joint_state(0.0, {}, 1.0, joints)) + size_of(make_twist({})) +
                                       size_of(make_odometry(0.0, name, {}, Eigen::Matrix3d::Zero(), {}, {}, odom)) +
                                       size_of(make_status(0.0, {})) + size_of(pose_stamped({}));
  const std::uint64_t per_ranging_robot = tags * size_of(make_uwb_ranges(0.0, name, ranges, uwb, tags - 1));
  const std::uint64_t per_broadcast_robot = size_of(make_frame_broadcast({}));
  std::vector<PoseStampedMsg> poses(path_steps(steps).size(), pose_stamped({}));
  PathMsg reference{};
  reference.header = map_header(0.0);
  reference.poses._length = reference.poses._maximum = static_cast<std::uint32_t>(poses.size());
  reference.poses._buffer = poses.data();
  const std::uint64_t path = size_of(reference);

  constexpr std::uint64_t kRecord = 9 + 22;  // a message record's opcode, length and fields
  RecordEstimate estimate;
  estimate.messages = steps * (1 + robots * 5) + ranging * robots * tags + broadcasts * robots + robots;
  estimate.bytes = estimate.messages * kRecord + steps * size_of(make_clock(0.0)) + steps * robots * per_step_robot +
                   ranging * robots * per_ranging_robot + broadcasts * robots * per_broadcast_robot + robots * path;
  return estimate;
}

void Recorder::require_within_budget(const Scenario& scenario, const Plan& plan) {
  require_within(estimate(scenario, plan));
}

void Recorder::require_within_budget(const Scenario& scenario) {
  require_within(
      estimate(scenario, formation_followers(scenario.formation).size() + 1, run_duration_before_planning(scenario)));
}

Recorder::Recorder(const std::filesystem::path& path, const Scenario& scenario, const Plan& plan) : path_(path) {
  require_within_budget(scenario, plan);
  record::McapWriterOptions options;
  options.library = "formation (MCAP writer of the specification)";
  try {
    writer_.emplace(path, options);
  } catch (const record::McapError& error) {
    throw ParameterError("--record", error.what());
  }
  std::map<std::string_view, std::uint16_t> schemas;
  const auto channel = [&](std::string_view type, const std::string& topic, QosProfile qos, bool latched) {
    auto found = schemas.find(type);
    if (found == schemas.end()) {
      found = schemas.emplace(type, writer_->add_schema(type, "ros2msg", ros2msg_schema(type))).first;
    }
    return writer_->add_channel(
        found->second, topic, "cdr",
        {{"offered_qos_profiles", qos_yaml(qos, latched)}, {"topic_type_hash", type_hash(type)}});
  };
  clock_ = channel(kClockType, "/clock", QosProfile::ros_clock, false);
  for (const RobotPlan& robot : plan.robots) {
    for (const TopicInfo& topic : kTopicInfo) {
      channels_.push_back(
          channel(topic.type, "/" + robot.name + "/" + std::string(topic.suffix), topic.qos, topic.latched));
    }
  }
  write_paths(scenario, plan);
}

void Recorder::write_paths(const Scenario& scenario, const Plan& plan) {
  const std::vector<double> times = sample_times(run_duration(scenario, plan), scenario.sim.dt);
  const std::vector<std::size_t> steps = path_steps(times.size());
  std::vector<PoseStampedMsg> poses(steps.size());
  for (std::size_t i = 0; i < plan.robots.size(); ++i) {
    for (std::size_t j = 0; j < steps.size(); ++j) poses[j] = pose_stamped(reference_at(plan, i, times[steps[j]]));
    PathMsg path{};
    path.header = map_header(0.0);
    path.poses._length = path.poses._maximum = static_cast<std::uint32_t>(poses.size());
    path.poses._buffer = poses.data();
    static_cast<void>(write(i, RecordedTopic::reference, 0.0, path));
  }
}

bool Recorder::put(std::uint16_t channel, const TimeMsg& stamp, const void* sample,
                   const dds_topic_descriptor_t* descriptor) noexcept {
  try {
    const std::vector<unsigned char> bytes = serialize(sample, descriptor);
    const std::uint64_t time = nanoseconds(stamp);
    if (writer_->write(channel, time, time, {reinterpret_cast<const std::byte*>(bytes.data()), bytes.size()}))
      return true;
  } catch (const std::bad_alloc&) {
    // counted below
  }
  ++failed_;
  return false;
}

bool Recorder::write_clock(double t) noexcept {
  const ClockMsg clock = make_clock(t);
  return put(clock_, clock.clock, &clock, Descriptor<ClockMsg>::get());
}

bool Recorder::write_references(double t, const std::vector<ReferenceState>& references) noexcept {
  bool ok = true;
  for (std::size_t i = 0; i < references.size(); ++i) {
    ReferenceState reference = references[i];
    reference.t = t;
    ok = write(i, RecordedTopic::reference_pose, t, pose_stamped(reference)) && ok;
  }
  return ok;
}

void Recorder::close() { writer_->close(); }

RunRecorder::RunRecorder(Recorder& recorder, const Scenario& scenario, const Plan& plan)
    : recorder_(recorder),
      scenario_(scenario),
      period_(ranging_period(scenario)),
      broadcast_period_(broadcast_period(scenario)),
      joints_(plan.robots.size()),
      uwb_(plan.robots.size()),
      odom_(plan.robots.size()),
      tags_(scenario.uwb.body_tags().size()),
      encoders_(plan.robots.size()),
      ranges_(plan.robots.size()) {
  for (const RobotPlan& robot : plan.robots) names_.push_back(robot.name);
}

void RunRecorder::on_measurements(std::size_t robot, double /*t*/, const std::optional<WheelSpeeds>& odometry,
                                  std::span<const RangeMeasurement> ranges) {
  encoders_.at(robot) = odometry;
  ranges_.at(robot).assign(ranges.begin(), ranges.end());
}

// A fix is computed inside each robot's node and never published: nothing to record.
void RunRecorder::on_fix(std::size_t /*robot*/, const FixSample& /*fix*/) {}

void RunRecorder::on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) {
  const bool ranging = k % period_ == 0;
  const double radius = scenario_.motor.nominal.wheel_radius;
  const double wheel_base = scenario_.robot.wheel_base;
  const Eigen::Vector2d twist_variance = body_velocity_variance(scenario_.sim.odometry_noise, wheel_base);
  // The world's order: every robot's encoders (at the first step, before any reading, the true wheel
  // speeds, as the world publishes them), then the ranges tag by tag, then the clock; then each node's answer.
  for (std::size_t i = 0; i < robots.size(); ++i) {
    const WheelSpeeds wheels = encoders_[i].value_or(robots[i].wheels);
    static_cast<void>(
        recorder_.write(i, RecordedTopic::joint_states, t, make_joint_state(t, wheels, radius, joints_[i])));
  }
  if (ranging) {
    for (std::size_t i = 0; i < robots.size(); ++i) {
      for (std::size_t tag = 0; tag < tags_; ++tag) {
        tag_ranges_.clear();
        for (const RangeMeasurement& range : ranges_[i]) {
          if (range.tag == tag) tag_ranges_.push_back(range);
        }
        static_cast<void>(recorder_.write(i, RecordedTopic::uwb_ranges, t,
                                          make_uwb_ranges(t, names_[i], tag_ranges_, uwb_[i], tag)));
      }
    }
  }
  static_cast<void>(recorder_.write_clock(t));
  for (std::size_t i = 0; i < robots.size(); ++i) {
    const RobotSample& step = robots[i];
    if (broadcasts_at(k, broadcast_period_)) {
      const FrameBroadcast state{t, step.estimate, step.reference.v, step.reference.omega, step.reference.accel, 0.0};
      static_cast<void>(recorder_.write(i, RecordedTopic::frame_broadcast, t, make_frame_broadcast(state)));
    }
    static_cast<void>(recorder_.write(i, RecordedTopic::cmd_vel, t, make_twist(step.command)));
    static_cast<void>(recorder_.write(i, RecordedTopic::odom, t,
                                      make_odometry(t, names_[i], step.estimate, Eigen::Matrix3d::Zero(),
                                                    body_velocity(step.wheels, wheel_base), twist_variance, odom_[i])));
    NodeStatus status;
    status.code = to_status_code(step.status);
    status.status = step.status;
    status.command = step.command;
    static_cast<void>(recorder_.write(i, RecordedTopic::status, t, make_status(t, status)));
  }
  std::vector<ReferenceState> references;
  references.reserve(robots.size());
  for (const RobotSample& step : robots) references.push_back(step.reference);
  static_cast<void>(recorder_.write_references(t, references));
}

}  // namespace formation::dds
