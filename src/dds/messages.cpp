#include "formation/dds/messages.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <numbers>
#include <set>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"
#include "formation/io/recording_log.hpp"

namespace formation::dds {

namespace {

constexpr std::string_view kMapFrame = "map";

bool finite(std::initializer_list<double> values) {
  return std::all_of(values.begin(), values.end(), [](double value) { return std::isfinite(value); });
}

// A header whose stamp is a valid ROS time; its frame is checked only where it names something (a UWB tag).
std::optional<double> stamp_of(const std_msgs_msg_dds__Header_& header) { return from_ros_time(header.stamp); }

std_msgs_msg_dds__Header_ make_header(double t, const char* frame_id) noexcept {
  std_msgs_msg_dds__Header_ header{};
  header.stamp = to_ros_time(t);
  header.frame_id = const_cast<char*>(frame_id);  // the C type is not const-correct; DDS only reads it
  return header;
}

}  // namespace

std::string topic_name(const std::string& robot, RobotTopic topic) {
  return "rt/" + robot + "/" + enum_name<RobotTopic>(kRobotTopicNames, topic);
}

void require_ros_name(const std::string& robot, const std::string& field) {
  if (!is_robot_name(robot)) {
    // The name is only shown when it is short: it comes from the command line as the user typed it.
    const std::string shown = robot.size() <= kMaxRobotNameLength ? "\"" + robot + "\" " : std::string();
    throw ParameterError(field, shown + "cannot be a ROS 2 namespace: " + std::string(kRobotNameRule));
  }
}

void require_ros_names(const Plan& plan) {
  const std::vector<FollowerSpec>& listed = plan.params.formation.followers;
  for (const RobotPlan& robot : plan.robots) {
    const auto entry =
        std::find_if(listed.begin(), listed.end(), [&](const FollowerSpec& f) { return f.name == robot.name; });
    require_ros_name(robot.name, entry == listed.end()
                                     ? "robot"
                                     : "formation.followers[" + std::to_string(entry - listed.begin()) + "].name");
  }
}

std::string to_string(DropReason reason) { return enum_name<DropReason>(kDropReasonNames, reason); }

void DropCounters::record(DropReason reason) noexcept {
  if (reason != DropReason::none) ++counts_[static_cast<std::size_t>(reason)];
}

std::uint64_t DropCounters::count(DropReason reason) const noexcept {
  return counts_[static_cast<std::size_t>(reason)];
}

std::uint64_t DropCounters::total() const noexcept {
  std::uint64_t sum = 0;
  for (const std::uint64_t count : counts_) sum += count;
  return sum;
}

nlohmann::json DropCounters::to_json() const {
  nlohmann::json json = nlohmann::json::object();
  for (std::size_t i = 1; i < kDropReasons; ++i) {
    if (counts_[i] > 0) json[to_string(static_cast<DropReason>(i))] = counts_[i];
  }
  json["total"] = total();
  return json;
}

TimeMsg to_ros_time(double seconds) noexcept {
  TimeMsg time{};
  if (!std::isfinite(seconds)) return time;
  double whole = std::floor(seconds);
  auto nanosec = static_cast<std::int64_t>(std::llround((seconds - whole) * 1e9));
  if (nanosec >= 1'000'000'000) {
    nanosec -= 1'000'000'000;
    whole += 1.0;
  }
  time.sec = static_cast<std::int32_t>(whole);
  time.nanosec = static_cast<std::uint32_t>(nanosec);
  return time;
}

std::optional<double> from_ros_time(const TimeMsg& time) noexcept {
  if (time.nanosec >= 1'000'000'000U) return std::nullopt;
  return static_cast<double>(time.sec) + static_cast<double>(time.nanosec) * 1e-9;
}

StepTimes::StepTimes(std::vector<double> times, double dt) : times_(std::move(times)), dt_(dt) {
  if (times_.empty()) throw std::invalid_argument("StepTimes: no steps");
  if (!(dt > 0.0)) throw std::invalid_argument("StepTimes: dt must be positive");
}

std::optional<std::size_t> StepTimes::index_of(double t) const noexcept {
  if (!std::isfinite(t) || t < -0.25 * dt_) return std::nullopt;
  const double index = std::round(t / dt_);
  if (index >= static_cast<double>(times_.size())) return std::nullopt;
  const auto k = static_cast<std::size_t>(index);
  if (std::abs(times_[k] - t) > 0.25 * dt_) return std::nullopt;
  return k;
}

geometry_msgs_msg_dds__Quaternion_ yaw_to_quaternion(double yaw) noexcept {
  return {0.0, 0.0, std::sin(0.5 * yaw), std::cos(0.5 * yaw)};
}

double quaternion_to_yaw(const geometry_msgs_msg_dds__Quaternion_& q) noexcept {
  return std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
}

ClockMsg make_clock(double t) noexcept { return ClockMsg{to_ros_time(t)}; }

TwistMsg make_twist(const VelocityCommand& command) noexcept {
  TwistMsg msg{};
  msg.linear.x = command.v;
  msg.angular.z = command.omega;
  return msg;
}

Checked<VelocityCommand> check_twist(const TwistMsg& msg, double wheel_base, double max_wheel_speed) noexcept {
  if (!finite({msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y, msg.angular.z})) {
    return {{}, DropReason::non_finite};
  }
  constexpr double kZero = 1e-9;
  if (std::abs(msg.linear.y) > kZero || std::abs(msg.linear.z) > kZero || std::abs(msg.angular.x) > kZero ||
      std::abs(msg.angular.y) > kZero) {
    return {{}, DropReason::out_of_range};
  }
  const double fastest_wheel = std::abs(msg.linear.x) + 0.5 * wheel_base * std::abs(msg.angular.z);
  if (fastest_wheel > max_wheel_speed * (1.0 + 1e-6)) return {{}, DropReason::out_of_range};
  return {{msg.linear.x, msg.angular.z}, DropReason::none};
}

JointStateMsg make_joint_state(double t, const WheelSpeeds& wheels, double wheel_radius,
                               JointStateBuffer& buffer) noexcept {
  buffer.names = {const_cast<char*>(kWheelJoints[0].data()), const_cast<char*>(kWheelJoints[1].data())};
  buffer.velocity = {wheels.left / wheel_radius, wheels.right / wheel_radius};
  JointStateMsg msg{};
  msg.header = make_header(t, buffer.frame_id.c_str());
  msg.name._length = msg.name._maximum = 2;
  msg.name._buffer = buffer.names.data();
  msg.velocity._length = msg.velocity._maximum = 2;
  msg.velocity._buffer = buffer.velocity.data();
  return msg;
}

Checked<Stamped<WheelSpeeds>> check_joint_state(const JointStateMsg& msg, double wheel_radius,
                                                double max_wheel_speed) noexcept {
  const std::optional<double> t = stamp_of(msg.header);
  if (!t || msg.name._length != 2 || msg.velocity._length != 2 || msg.name._buffer == nullptr ||
      msg.velocity._buffer == nullptr || (msg.position._length != 0 && msg.position._length != 2) ||
      (msg.effort._length != 0 && msg.effort._length != 2)) {
    return {{}, DropReason::malformed};
  }
  for (std::size_t i = 0; i < 2; ++i) {
    const char* name = msg.name._buffer[i];
    if (name == nullptr || kWheelJoints[i] != name) return {{}, DropReason::malformed};
  }
  const double left = msg.velocity._buffer[0] * wheel_radius;
  const double right = msg.velocity._buffer[1] * wheel_radius;
  if (!finite({left, right})) return {{}, DropReason::non_finite};
  if (std::abs(left) > 2.0 * max_wheel_speed || std::abs(right) > 2.0 * max_wheel_speed) {
    return {{}, DropReason::out_of_range};
  }
  return {{*t, {left, right}}, DropReason::none};
}

UwbRangesMsg make_uwb_ranges(double t, const std::string& robot, std::span<const RangeMeasurement> ranges,
                             UwbRangesBuffer& buffer, std::size_t tag) {
  buffer.frame_id = io::uwb_tag_frame(robot, tag);
  buffer.ranges.clear();
  for (const RangeMeasurement& range : ranges) {
    buffer.ranges.push_back({static_cast<std::uint32_t>(range.anchor), range.range_m});
  }
  UwbRangesMsg msg{};
  msg.header = make_header(t, buffer.frame_id.c_str());
  msg.ranges._length = msg.ranges._maximum = static_cast<std::uint32_t>(buffer.ranges.size());
  msg.ranges._buffer = buffer.ranges.empty() ? nullptr : buffer.ranges.data();
  return msg;
}

Checked<Stamped<TagRanges>> check_uwb_ranges(const UwbRangesMsg& msg, const std::string& robot, std::size_t tags,
                                             std::size_t anchors, double max_range) {
  const std::optional<double> t = stamp_of(msg.header);
  if (!t || (msg.ranges._length > 0 && msg.ranges._buffer == nullptr) || msg.ranges._length > anchors ||
      msg.header.frame_id == nullptr) {
    return {{}, DropReason::malformed};
  }
  const std::optional<std::size_t> tag = io::uwb_tag_of(msg.header.frame_id, robot);
  if (!tag || *tag >= tags) return {{}, DropReason::malformed};
  Stamped<TagRanges> result{*t, {*tag, {}}};
  std::set<std::uint32_t> seen;
  for (std::uint32_t i = 0; i < msg.ranges._length; ++i) {
    const formation_msgs_msg_dds__UwbRange_& range = msg.ranges._buffer[i];
    if (!std::isfinite(range.range)) return {{}, DropReason::non_finite};
    if (range.anchor >= anchors || !seen.insert(range.anchor).second) return {{}, DropReason::malformed};
    if (range.range < 0.0 || range.range > 2.0 * max_range) return {{}, DropReason::out_of_range};
    result.value.ranges.push_back({range.anchor, range.range, *tag});
  }
  return {std::move(result), DropReason::none};
}

void StepRanges::add(const TagRanges& tag) {
  if (tag.tag >= heard_.size()) return;  // check_uwb_ranges drops a message of another tag
  std::erase_if(ranges_, [&](const RangeMeasurement& range) { return range.tag == tag.tag; });
  const auto after =
      std::find_if(ranges_.begin(), ranges_.end(), [&](const RangeMeasurement& range) { return range.tag > tag.tag; });
  ranges_.insert(after, tag.ranges.begin(), tag.ranges.end());
  heard_.at(tag.tag) = true;
}

bool StepRanges::complete() const noexcept {
  return std::all_of(heard_.begin(), heard_.end(), [](bool heard) { return heard; });
}

namespace {
// The fields the two planar state messages share: a map-frame stamp equal to the plan time, the pose, v, ω.
template <typename Msg, typename State>
Msg make_planar_state(const State& state) noexcept {
  Msg msg{};
  msg.header = make_header(state.t, kMapFrame.data());
  msg.plan_time = state.t;
  msg.pose = {state.pose.x, state.pose.y, state.pose.heading};
  msg.v = state.v;
  msg.omega = state.omega;
  return msg;
}

// The checks of those shared fields and of `extra`, in the order that decides a faulty message's reason:
// a readable stamp, finite values, a stamp that agrees with the plan time, a wrapped heading.
template <typename Msg>
DropReason check_planar_state(const Msg& msg, std::initializer_list<double> extra) noexcept {
  const std::optional<double> stamp = stamp_of(msg.header);
  if (!stamp) return DropReason::malformed;
  if (!finite({msg.plan_time, msg.pose.x, msg.pose.y, msg.pose.theta, msg.v, msg.omega}) || !finite(extra)) {
    return DropReason::non_finite;
  }
  if (std::abs(*stamp - msg.plan_time) > 1e-3) return DropReason::malformed;
  if (std::abs(msg.pose.theta) > std::numbers::pi + 1e-9) return DropReason::out_of_range;
  return DropReason::none;
}
}  // namespace

FrameBroadcastMsg make_frame_broadcast(const FrameBroadcast& state) noexcept {
  auto msg = make_planar_state<FrameBroadcastMsg>(state);
  msg.accel = state.accel;
  msg.alpha = state.alpha;
  return msg;
}

Checked<FrameBroadcast> check_frame_broadcast(const FrameBroadcastMsg& msg) noexcept {
  if (const DropReason reason = check_planar_state(msg, {msg.accel, msg.alpha}); reason != DropReason::none) {
    return {{}, reason};
  }
  FrameBroadcast state;
  state.t = msg.plan_time;
  state.pose = {msg.pose.x, msg.pose.y, msg.pose.theta};
  state.v = msg.v;
  state.omega = msg.omega;
  state.accel = msg.accel;
  state.alpha = msg.alpha;
  return {state, DropReason::none};
}

NeighborStateMsg make_neighbor_state(const NeighborState& state) noexcept {
  auto msg = make_planar_state<NeighborStateMsg>(state);
  msg.position_std = state.position_std;
  return msg;
}

Checked<NeighborState> check_neighbor_state(const NeighborStateMsg& msg) noexcept {
  if (const DropReason reason = check_planar_state(msg, {msg.position_std}); reason != DropReason::none) {
    return {{}, reason};
  }
  if (msg.position_std < 0.0) return {{}, DropReason::out_of_range};
  return {{msg.plan_time, {msg.pose.x, msg.pose.y, msg.pose.theta}, msg.v, msg.omega, msg.position_std},
          DropReason::none};
}

namespace {
// A row-major 6 × 6 covariance over (x, y, z, roll, pitch, yaw) from the planar one over (x, y, yaw); what a
// planar robot does not estimate gets kUnestimatedVariance.
void set_planar_covariance(double (&covariance)[36], const Eigen::Matrix3d& planar) {
  constexpr std::array<std::size_t, 3> kPlanar{0, 1, 5};
  for (const std::size_t i : {2U, 3U, 4U}) covariance[i * 7] = kUnestimatedVariance;
  for (std::size_t r = 0; r < 3; ++r) {
    for (std::size_t c = 0; c < 3; ++c) {
      covariance[kPlanar[r] * 6 + kPlanar[c]] = planar(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c));
    }
  }
}
}  // namespace

OdometryMsg make_odometry(double t, const std::string& robot, const Pose2& estimate,
                          const Eigen::Matrix3d& pose_covariance, const Eigen::Vector2d& body_velocity,
                          const Eigen::Vector2d& twist_variance, OdometryBuffer& buffer) noexcept {
  buffer.child_frame_id = robot + "/base_link";
  OdometryMsg msg{};
  msg.header = make_header(t, kMapFrame.data());
  msg.child_frame_id = buffer.child_frame_id.data();
  msg.pose.pose.position = {estimate.x, estimate.y, 0.0};
  msg.pose.pose.orientation = yaw_to_quaternion(estimate.heading);
  msg.twist.twist.linear.x = body_velocity.x();
  msg.twist.twist.angular.z = body_velocity.y();
  set_planar_covariance(msg.pose.covariance, pose_covariance);
  // The lateral speed is not measured.
  set_planar_covariance(msg.twist.covariance,
                        Eigen::Vector3d(twist_variance.x(), kUnestimatedVariance, twist_variance.y()).asDiagonal());
  return msg;
}

Checked<Stamped<Pose2>> check_odometry(const OdometryMsg& msg) noexcept {
  const std::optional<double> t = stamp_of(msg.header);
  if (!t) return {{}, DropReason::malformed};
  const auto& p = msg.pose.pose.position;
  const auto& q = msg.pose.pose.orientation;
  if (!finite({p.x, p.y, p.z, q.x, q.y, q.z, q.w})) return {{}, DropReason::non_finite};
  if (std::abs(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1.0) > 1e-6) return {{}, DropReason::malformed};
  return {{*t, {p.x, p.y, quaternion_to_yaw(q)}}, DropReason::none};
}

std::uint8_t to_status_code(AgentStatus status) noexcept {
  switch (status) {
    case AgentStatus::tracking: return formation_msgs_msg_dds__RobotStatus_Constants_TRACKING;
    case AgentStatus::holding: return formation_msgs_msg_dds__RobotStatus_Constants_HOLDING;
    case AgentStatus::parent_lost: return formation_msgs_msg_dds__RobotStatus_Constants_LEADER_LOST;
    case AgentStatus::waiting_for_parent: return formation_msgs_msg_dds__RobotStatus_Constants_WAITING_FOR_LEADER;
  }
  return formation_msgs_msg_dds__RobotStatus_Constants_WAITING_FOR_LEADER;
}

RobotStatusMsg make_status(double t, const NodeStatus& status) noexcept {
  RobotStatusMsg msg{};
  msg.header = make_header(t, "");
  msg.status = status.code;
  msg.command = make_twist(status.command);
  msg.dropped_messages = status.dropped_messages;
  switch (status.safety) {
    case SafetyAction::none: msg.safety = formation_msgs_msg_dds__RobotStatus_Constants_SAFETY_NONE; break;
    case SafetyAction::adjusted: msg.safety = formation_msgs_msg_dds__RobotStatus_Constants_SAFETY_ADJUSTED; break;
    case SafetyAction::blocked: msg.safety = formation_msgs_msg_dds__RobotStatus_Constants_SAFETY_BLOCKED; break;
  }
  msg.safety_change = make_twist(status.safety_change);
  return msg;
}

Checked<Stamped<NodeStatus>> check_status(const RobotStatusMsg& msg) noexcept {
  const std::optional<double> t = stamp_of(msg.header);
  if (!t) return {{}, DropReason::malformed};
  NodeStatus status;
  status.code = msg.status;
  switch (msg.status) {
    case formation_msgs_msg_dds__RobotStatus_Constants_READY: break;
    case formation_msgs_msg_dds__RobotStatus_Constants_TRACKING: status.status = AgentStatus::tracking; break;
    case formation_msgs_msg_dds__RobotStatus_Constants_HOLDING: status.status = AgentStatus::holding; break;
    case formation_msgs_msg_dds__RobotStatus_Constants_LEADER_LOST: status.status = AgentStatus::parent_lost; break;
    case formation_msgs_msg_dds__RobotStatus_Constants_WAITING_FOR_LEADER:
      status.status = AgentStatus::waiting_for_parent;
      break;
    default: return {{}, DropReason::malformed};
  }
  if (!finite({msg.command.linear.x, msg.command.angular.z})) return {{}, DropReason::non_finite};
  status.command = {msg.command.linear.x, msg.command.angular.z};
  status.dropped_messages = msg.dropped_messages;
  switch (msg.safety) {
    case formation_msgs_msg_dds__RobotStatus_Constants_SAFETY_NONE: status.safety = SafetyAction::none; break;
    case formation_msgs_msg_dds__RobotStatus_Constants_SAFETY_ADJUSTED: status.safety = SafetyAction::adjusted; break;
    case formation_msgs_msg_dds__RobotStatus_Constants_SAFETY_BLOCKED: status.safety = SafetyAction::blocked; break;
    default: return {{}, DropReason::malformed};
  }
  if (!finite({msg.safety_change.linear.x, msg.safety_change.angular.z})) return {{}, DropReason::non_finite};
  status.safety_change = {msg.safety_change.linear.x, msg.safety_change.angular.z};
  return {{*t, status}, DropReason::none};
}

}  // namespace formation::dds
