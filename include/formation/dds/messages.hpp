#pragma once
// The runtime's messages on the wire: ROS 2 types (idlc-generated from dds/idl/*.idl, module
// <pkg>::msg::dds_, final, XCDR1) and the project's own formation_msgs. This header names every topic,
// converts between the messages and the library's values, and checks every message a node receives:
// a malformed or out-of-range one is dropped with a reason and counted, never acted on.

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "formation/control/robot_agent.hpp"
#include "formation/control/tracking.hpp"
#include "formation/core/enum_names.hpp"
#include "formation/core/kinematics.hpp"
#include "formation/dds/entities.hpp"
#include "formation/localization/uwb.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/scenario.hpp"

#include "formation_msgs.h"
#include "geometry_msgs.h"
#include "nav_msgs.h"
#include "rosgraph_msgs.h"
#include "sensor_msgs.h"

namespace formation::dds {

using TimeMsg = builtin_interfaces_msg_dds__Time_;
using TwistMsg = geometry_msgs_msg_dds__Twist_;
using OdometryMsg = nav_msgs_msg_dds__Odometry_;
using JointStateMsg = sensor_msgs_msg_dds__JointState_;
using ClockMsg = rosgraph_msgs_msg_dds__Clock_;
/// A FrameBroadcast on the wire: the DDS type formation_msgs/LeaderState, a name kept for ROS 2 tools and recordings.
using FrameBroadcastMsg = formation_msgs_msg_dds__LeaderState_;
using UwbRangesMsg = formation_msgs_msg_dds__UwbRanges_;
using RobotStatusMsg = formation_msgs_msg_dds__RobotStatus_;
using NeighborStateMsg = formation_msgs_msg_dds__NeighborState_;

// --- topics: ROS 2 names with rmw's "rt/" prefix for topics ---

inline constexpr std::string_view kClockTopic = "rt/clock";

/// The per-robot topics, under the robot's namespace: rt/<robot>/<suffix>.
/// frame_broadcast: what a robot tells its children (FrameBroadcast), on the topic named leader_state;
/// neighbor_state: what it tells the safety filters of the robots near it (NeighborState).
enum class RobotTopic { cmd_vel, odom, joint_states, uwb_ranges, frame_broadcast, status, neighbor_state };

/// Each topic's name under the robot's namespace.
inline constexpr EnumName<RobotTopic> kRobotTopicNames[]{{RobotTopic::cmd_vel, "cmd_vel"},
                                                         {RobotTopic::odom, "odom"},
                                                         {RobotTopic::joint_states, "joint_states"},
                                                         {RobotTopic::uwb_ranges, "uwb/ranges"},
                                                         {RobotTopic::frame_broadcast, "leader_state"},
                                                         {RobotTopic::status, "status"},
                                                         {RobotTopic::neighbor_state, "neighbor_state"}};

[[nodiscard]] std::string topic_name(const std::string& robot, RobotTopic topic);

/// A robot name is used as a ROS 2 namespace: [A-Za-z_][A-Za-z0-9_]*. Throws ParameterError on `field`
/// (where the name was given) otherwise.
void require_ros_name(const std::string& robot, const std::string& field);
/// Every robot of the plan has a ROS 2 name; an offending follower is named by its scenario key
/// (formation.followers[i].name).
void require_ros_names(const Plan& plan);

/// The wheel joints of JointState, in this order.
inline constexpr std::array<std::string_view, 2> kWheelJoints{"left_wheel_joint", "right_wheel_joint"};

// --- why a message was dropped ---

enum class DropReason : std::uint8_t {
  none,          ///< accepted
  non_finite,    ///< a NaN or infinite field
  out_of_range,  ///< an impossible value: a speed beyond the robot's limits, an unknown anchor, a negative range
  stale,         ///< a time in the past: older than what was already used
  future,        ///< a time ahead of the clock
  malformed,     ///< wrong sizes, names or enum values, or a time that is no step of the run
};
inline constexpr std::size_t kDropReasons = 6;

[[nodiscard]] std::string to_string(DropReason reason);

inline constexpr EnumName<DropReason> kDropReasonNames[]{
    {DropReason::none, "none"},   {DropReason::non_finite, "non_finite"}, {DropReason::out_of_range, "out_of_range"},
    {DropReason::stale, "stale"}, {DropReason::future, "future"},         {DropReason::malformed, "malformed"}};

/// Dropped messages, by reason.
class DropCounters {
 public:
  void record(DropReason reason) noexcept;
  [[nodiscard]] std::uint64_t count(DropReason reason) const noexcept;
  [[nodiscard]] std::uint64_t total() const noexcept;
  /// {"non_finite": n, ...} with the reasons that occurred, and "total".
  [[nodiscard]] nlohmann::json to_json() const;

 private:
  std::array<std::uint64_t, kDropReasons> counts_{};
};

/// A value taken from a message, or the reason the message was dropped.
template <typename T>
struct Checked {
  T value{};
  DropReason reason{DropReason::none};
  [[nodiscard]] bool ok() const noexcept { return reason == DropReason::none; }
};

/// A value and the time it is for.
template <typename T>
struct Stamped {
  double t{0.0};
  T value{};
};

// --- time ---

/// Seconds as ROS time: sec = ⌊t⌋, nanosec = the rest rounded to the nanosecond (carried into sec).
[[nodiscard]] TimeMsg to_ros_time(double seconds) noexcept;
/// ROS time as seconds; nothing for a nanosec field of 10⁹ or more.
[[nodiscard]] std::optional<double> from_ros_time(const TimeMsg& time) noexcept;

/// The run's step times (every sim.dt, the last at the run's end exactly), to identify the step a
/// stamp belongs to.
class StepTimes {
 public:
  StepTimes(std::vector<double> times, double dt);
  /// The index of the step whose time is within a quarter step of `t`; nothing when none is.
  [[nodiscard]] std::optional<std::size_t> index_of(double t) const noexcept;
  [[nodiscard]] double at(std::size_t k) const { return times_.at(k); }
  [[nodiscard]] std::size_t size() const noexcept { return times_.size(); }
  [[nodiscard]] double dt() const noexcept { return dt_; }

 private:
  std::vector<double> times_;
  double dt_;
};

// --- conversions (each message type: make_* to build it, check_* to validate what was received) ---

/// Yaw of a planar pose as a quaternion about z, and back (the yaw of any unit quaternion).
[[nodiscard]] geometry_msgs_msg_dds__Quaternion_ yaw_to_quaternion(double yaw) noexcept;
[[nodiscard]] double quaternion_to_yaw(const geometry_msgs_msg_dds__Quaternion_& q) noexcept;

[[nodiscard]] ClockMsg make_clock(double t) noexcept;

[[nodiscard]] TwistMsg make_twist(const VelocityCommand& command) noexcept;
/// A differential drive's command: linear.x and angular.z, finite; the other four components zero
/// (|·| ≤ 1e-9, else out_of_range: the robot cannot move sideways); neither wheel beyond
/// `max_wheel_speed` (+1e-6 relative, for rounding), else out_of_range.
[[nodiscard]] Checked<VelocityCommand> check_twist(const TwistMsg& msg, double wheel_base,
                                                   double max_wheel_speed) noexcept;

/// The storage a JointState points into (the message holds pointers only).
struct JointStateBuffer {
  std::array<char*, 2> names{};
  std::array<double, 2> velocity{};
  std::string frame_id;
};
/// The wheel encoders as sensor_msgs/JointState: names kWheelJoints, velocity in rad/s
/// (ground speed / wheel_radius), position and effort empty. `buffer` must outlive the message.
[[nodiscard]] JointStateMsg make_joint_state(double t, const WheelSpeeds& wheels, double wheel_radius,
                                             JointStateBuffer& buffer) noexcept;
/// Two velocities named kWheelJoints (position and effort may be empty or of length 2), finite,
/// each wheel's ground speed within 2·max_wheel_speed.
[[nodiscard]] Checked<Stamped<WheelSpeeds>> check_joint_state(const JointStateMsg& msg, double wheel_radius,
                                                              double max_wheel_speed) noexcept;

/// The storage a UwbRanges points into.
struct UwbRangesBuffer {
  std::vector<formation_msgs_msg_dds__UwbRange_> ranges;
  std::string frame_id;
};
/// One tag's ranges: the header's frame_id is the tag's frame, io::uwb_tag_frame(robot, tag).
[[nodiscard]] UwbRangesMsg make_uwb_ranges(double t, const std::string& robot, std::span<const RangeMeasurement> ranges,
                                           UwbRangesBuffer& buffer, std::size_t tag = 0);

/// One tag's ranges of a ranging step, as one UwbRanges carries them.
struct TagRanges {
  std::size_t tag{0};                    ///< index into UwbParams::body_tags()
  std::vector<RangeMeasurement> ranges;  ///< each with this tag
};
/// The tag named by the frame_id (io::uwb_tag_of) one of `robot`'s `tags`, every anchor index below
/// `anchors` and unique, every range finite, ≥ 0 and within 2·max_range.
[[nodiscard]] Checked<Stamped<TagRanges>> check_uwb_ranges(const UwbRangesMsg& msg, const std::string& robot,
                                                           std::size_t tags, std::size_t anchors, double max_range);

/// A ranging step's ranges as they arrive, one UwbRanges per tag, kept in tag order: the order in which
/// the simulator measures them (World::ranges) and its robots fuse them.
class StepRanges {
 public:
  explicit StepRanges(std::size_t tags) : heard_(tags, false) {}
  /// A tag's ranges (tag below the count given); a second message of the same tag replaces the first.
  void add(const TagRanges& tag);
  /// Every tag's message has arrived.
  [[nodiscard]] bool complete() const noexcept;
  [[nodiscard]] const std::vector<RangeMeasurement>& ranges() const noexcept { return ranges_; }

 private:
  std::vector<RangeMeasurement> ranges_;
  std::vector<bool> heard_;
};

[[nodiscard]] NeighborStateMsg make_neighbor_state(const NeighborState& state) noexcept;
/// Finite fields, a stamp within a millisecond of plan_time, a heading in [−π, π] and a σ ≥ 0, else dropped;
/// the sender's speed is not bounded here: its own limits are not the receiver's to know.
[[nodiscard]] Checked<NeighborState> check_neighbor_state(const NeighborStateMsg& msg) noexcept;

[[nodiscard]] FrameBroadcastMsg make_frame_broadcast(const FrameBroadcast& state) noexcept;
/// Finite fields and a stamp within a millisecond of plan_time. The speed limits and the time in the
/// past are RobotAgent::on_parent_state's check (plausible()); a time ahead of the clock is the caller's.
[[nodiscard]] Checked<FrameBroadcast> check_frame_broadcast(const FrameBroadcastMsg& msg) noexcept;

/// The storage an Odometry points into.
struct OdometryBuffer {
  std::string child_frame_id;
};
/// The variance given to what a planar robot does not estimate (z, roll, pitch; their rates): m², rad².
inline constexpr double kUnestimatedVariance = 1e6;

/// The estimate as nav_msgs/Odometry in the "map" frame, child "<robot>/base_link", with the pose
/// covariance of (x, y, θ) placed at (x, y, yaw); the twist is the body velocity (v, ω) measured by the
/// wheel encoders with the variances `twist_variance` (m²/s², rad²/s²). What a planar robot does not
/// estimate gets kUnestimatedVariance.
[[nodiscard]] OdometryMsg make_odometry(double t, const std::string& robot, const Pose2& estimate,
                                        const Eigen::Matrix3d& pose_covariance, const Eigen::Vector2d& body_velocity,
                                        const Eigen::Vector2d& twist_variance, OdometryBuffer& buffer) noexcept;
/// Finite pose, a unit quaternion (within 1e-6).
[[nodiscard]] Checked<Stamped<Pose2>> check_odometry(const OdometryMsg& msg) noexcept;

[[nodiscard]] std::uint8_t to_status_code(AgentStatus status) noexcept;
inline constexpr std::uint8_t kStatusReady = formation_msgs_msg_dds__RobotStatus_Constants_READY;

/// A node's answer for one step.
struct NodeStatus {
  std::uint8_t code{kStatusReady};
  AgentStatus status{AgentStatus::waiting_for_parent};  ///< meaningless when code is kStatusReady
  VelocityCommand command;
  std::uint32_t dropped_messages{0};
  SafetyAction safety{SafetyAction::none};  ///< what the robot's safety filter did to its command
  VelocityCommand safety_change;            ///< the command minus the tracking law's
};
[[nodiscard]] RobotStatusMsg make_status(double t, const NodeStatus& status) noexcept;
/// A known status code and safety action, a finite command and change.
[[nodiscard]] Checked<Stamped<NodeStatus>> check_status(const RobotStatusMsg& msg) noexcept;

// --- the descriptor of every message type, for Reader<T> and Writer<T> ---

template <>
struct Descriptor<TwistMsg> {
  static const dds_topic_descriptor_t* get() noexcept { return &geometry_msgs_msg_dds__Twist__desc; }
};
template <>
struct Descriptor<OdometryMsg> {
  static const dds_topic_descriptor_t* get() noexcept { return &nav_msgs_msg_dds__Odometry__desc; }
};
template <>
struct Descriptor<JointStateMsg> {
  static const dds_topic_descriptor_t* get() noexcept { return &sensor_msgs_msg_dds__JointState__desc; }
};
template <>
struct Descriptor<ClockMsg> {
  static const dds_topic_descriptor_t* get() noexcept { return &rosgraph_msgs_msg_dds__Clock__desc; }
};
template <>
struct Descriptor<FrameBroadcastMsg> {
  static const dds_topic_descriptor_t* get() noexcept { return &formation_msgs_msg_dds__LeaderState__desc; }
};
template <>
struct Descriptor<UwbRangesMsg> {
  static const dds_topic_descriptor_t* get() noexcept { return &formation_msgs_msg_dds__UwbRanges__desc; }
};
template <>
struct Descriptor<NeighborStateMsg> {
  static const dds_topic_descriptor_t* get() noexcept { return &formation_msgs_msg_dds__NeighborState__desc; }
};
template <>
struct Descriptor<RobotStatusMsg> {
  static const dds_topic_descriptor_t* get() noexcept { return &formation_msgs_msg_dds__RobotStatus__desc; }
};

}  // namespace formation::dds
