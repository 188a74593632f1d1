// The runtime's messages: their bytes on the wire against an independent XCDR1 encoder (what ROS 2's
// rmw_cyclonedds reads), their ROS 2 type and topic names, the conversions, and the checks that drop
// malformed or out-of-range messages.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "formation/control/frame_broadcast.hpp"
#include "formation/core/validation.hpp"
#include "formation/dds/entities.hpp"
#include "formation/dds/launch.hpp"
#include "formation/dds/messages.hpp"
#include "formation/dds/nodes.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/scenario.hpp"
#include "wire_bytes.hpp"

namespace formation::dds {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Plain little-endian CDR (XCDR1, final types): primitives aligned to their size from the start of
/// the payload, strings as a uint32 length that counts the terminating NUL, sequences as a uint32
/// count. The 4-byte encapsulation header CDR_LE = {0x00, 0x01, 0x00, 0x00} comes first.
class CdrLittleEndian {
 public:
  void align(std::size_t n) {
    while ((bytes_.size() - 4) % n != 0) bytes_.push_back(0);
  }
  void u32(std::uint32_t value) {
    align(4);
    for (int i = 0; i < 4; ++i) bytes_.push_back(static_cast<std::uint8_t>(value >> (8 * i)));
  }
  void i32(std::int32_t value) { u32(static_cast<std::uint32_t>(value)); }
  void u8(std::uint8_t value) { bytes_.push_back(value); }
  void f64(double value) {
    align(8);
    std::uint64_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    for (int i = 0; i < 8; ++i) bytes_.push_back(static_cast<std::uint8_t>(bits >> (8 * i)));
  }
  void str(const std::string& text) {
    u32(static_cast<std::uint32_t>(text.size() + 1));
    for (const char c : text) bytes_.push_back(static_cast<std::uint8_t>(c));
    bytes_.push_back(0);
  }
  void header(std::int32_t sec, std::uint32_t nanosec, const std::string& frame) {
    i32(sec);
    u32(nanosec);
    str(frame);
  }
  [[nodiscard]] const std::vector<std::uint8_t>& bytes() const { return bytes_; }

 private:
  std::vector<std::uint8_t> bytes_{0x00, 0x01, 0x00, 0x00};
};

/// A writer and a reader of T in two participants of one process, to see a sample's serialized form.
template <typename T>
class WireCapture {
 public:
  explicit WireCapture(const std::string& topic)
      : topic_(topic),
        domain_(200 + static_cast<std::uint32_t>(getpid() % 30)),
        writer_participant_(domain_),
        reader_participant_(domain_),
        writer_(writer_participant_, topic, QosProfile::ros_default),
        reader_(reader_participant_, topic, QosProfile::ros_default) {}

  /// The bytes of `sample` as the reader receives them.
  std::vector<std::uint8_t> bytes_of(const T& sample) { return test::received_bytes(writer_, reader_, sample, topic_); }

  [[nodiscard]] std::string type_name() const {
    char name[256] = {0};
    const dds_entity_t topic = dds_get_topic(reader_.get());
    EXPECT_GT(dds_get_type_name(topic, name, sizeof name), 0);
    return name;
  }

 private:
  std::string topic_;
  std::uint32_t domain_;
  Participant writer_participant_;
  Participant reader_participant_;
  Writer<T> writer_;
  Reader<T> reader_;
};

/// CDR pads a sample's end to a multiple of 4; the padding is not part of the message.
std::vector<std::uint8_t> padded(std::vector<std::uint8_t> bytes) {
  while (bytes.size() % 4 != 0) bytes.push_back(0);
  return bytes;
}

TEST(DdsWire, TwistIsSixLittleEndianDoublesAfterTheCdrLeHeader) {
  WireCapture<TwistMsg> capture("rt/test/cmd_vel");
  EXPECT_EQ(capture.type_name(), "geometry_msgs::msg::dds_::Twist_");
  CdrLittleEndian expected;
  for (const double value : {0.75, 0.0, 0.0, 0.0, 0.0, -0.125}) expected.f64(value);
  const std::vector<std::uint8_t> bytes = capture.bytes_of(make_twist({0.75, -0.125}));
  ASSERT_GE(bytes.size(), 4U);
  EXPECT_EQ(bytes[1], 0x01) << "XCDR1 little-endian (CDR_LE) encapsulation";
  EXPECT_EQ(bytes, padded(expected.bytes()));
}

TEST(DdsWire, LeaderStateLayout) {
  WireCapture<FrameBroadcastMsg> capture("rt/test/leader_state");
  EXPECT_EQ(capture.type_name(), "formation_msgs::msg::dds_::LeaderState_");
  const FrameBroadcast state{12.25, {1.5, -2.0, 0.5}, 0.8, 0.1, 0.25, -0.01};
  CdrLittleEndian expected;
  expected.header(12, 250'000'000, "map");
  for (const double value : {12.25, 1.5, -2.0, 0.5, 0.8, 0.1, 0.25, -0.01}) expected.f64(value);
  EXPECT_EQ(capture.bytes_of(make_frame_broadcast(state)), padded(expected.bytes()));
}

TEST(DdsWire, UwbRangesLayout) {
  WireCapture<UwbRangesMsg> capture("rt/test/uwb/ranges");
  EXPECT_EQ(capture.type_name(), "formation_msgs::msg::dds_::UwbRanges_");
  const std::vector<RangeMeasurement> ranges{{0, 10.5}, {3, 42.0}};
  UwbRangesBuffer buffer;
  CdrLittleEndian expected;
  expected.header(1, 500'000'000, "left/uwb_tag");
  expected.u32(2);
  for (const RangeMeasurement& range : ranges) {
    expected.u32(static_cast<std::uint32_t>(range.anchor));
    expected.f64(range.range_m);
  }
  EXPECT_EQ(capture.bytes_of(make_uwb_ranges(1.5, "left", ranges, buffer)), padded(expected.bytes()));
}

TEST(DdsWire, JointStateLayout) {
  WireCapture<JointStateMsg> capture("rt/test/joint_states");
  EXPECT_EQ(capture.type_name(), "sensor_msgs::msg::dds_::JointState_");
  JointStateBuffer buffer;
  CdrLittleEndian expected;
  expected.header(0, 10'000'000, "");
  expected.u32(2);
  expected.str("left_wheel_joint");
  expected.str("right_wheel_joint");
  expected.u32(0);  // position
  expected.u32(2);  // velocity, rad/s
  expected.f64(0.5 / 0.1);
  expected.f64(-0.25 / 0.1);
  expected.u32(0);  // effort
  EXPECT_EQ(capture.bytes_of(make_joint_state(0.01, {0.5, -0.25}, 0.1, buffer)), padded(expected.bytes()));
}

TEST(DdsWire, OdometryLayout) {
  WireCapture<OdometryMsg> capture("rt/test/odom");
  EXPECT_EQ(capture.type_name(), "nav_msgs::msg::dds_::Odometry_");
  OdometryBuffer buffer;
  const double yaw = 0.3;
  CdrLittleEndian expected;
  expected.header(3, 0, "map");
  expected.str("leader/base_link");
  for (const double value : {4.0, 5.0, 0.0, 0.0, 0.0, std::sin(0.5 * yaw), std::cos(0.5 * yaw)}) expected.f64(value);
  // The pose covariance: (x, y, θ) at rows and columns 0, 1, 5 of the row-major 6 × 6; z, roll and pitch
  // not estimated.
  Eigen::Matrix3d pose_covariance;
  pose_covariance << 0.04, 0.01, 0.002, 0.01, 0.09, -0.003, 0.002, -0.003, 0.25;
  const double u = kUnestimatedVariance;
  const std::array<double, 36> pose_expected{0.04,  0.01,   0.0, 0.0, 0.0, 0.002,   //
                                             0.01,  0.09,   0.0, 0.0, 0.0, -0.003,  //
                                             0.0,   0.0,    u,   0.0, 0.0, 0.0,     //
                                             0.0,   0.0,    0.0, u,   0.0, 0.0,     //
                                             0.0,   0.0,    0.0, 0.0, u,   0.0,     //
                                             0.002, -0.003, 0.0, 0.0, 0.0, 0.25};
  for (const double value : pose_expected) expected.f64(value);
  for (const double value : {0.9, 0.0, 0.0, 0.0, 0.0, 0.2}) expected.f64(value);
  // The twist covariance: v at 0, ω at 35, the rest not measured.
  std::array<double, 36> twist_expected{};
  for (const std::size_t i : {7U, 14U, 21U, 28U}) twist_expected[i] = u;
  twist_expected[0] = 5e-5;
  twist_expected[35] = 8e-4;
  for (const double value : twist_expected) expected.f64(value);
  const auto msg = make_odometry(3.0, "leader", {4.0, 5.0, yaw}, pose_covariance, {0.9, 0.2}, {5e-5, 8e-4}, buffer);
  EXPECT_EQ(capture.bytes_of(msg), padded(expected.bytes()));
}

TEST(DdsWire, ClockAndStatusTypeNames) {
  WireCapture<ClockMsg> clock("rt/test/clock");
  EXPECT_EQ(clock.type_name(), "rosgraph_msgs::msg::dds_::Clock_");
  CdrLittleEndian expected;
  expected.i32(207);
  expected.u32(10'000'000);
  EXPECT_EQ(clock.bytes_of(make_clock(207.01)), padded(expected.bytes()));
  WireCapture<RobotStatusMsg> status("rt/test/status");
  EXPECT_EQ(status.type_name(), "formation_msgs::msg::dds_::RobotStatus_");
}

TEST(DdsTopics, RosNamesUnderTheRobotsNamespace) {
  EXPECT_EQ(topic_name("leader", RobotTopic::cmd_vel), "rt/leader/cmd_vel");
  EXPECT_EQ(topic_name("left", RobotTopic::odom), "rt/left/odom");
  EXPECT_EQ(topic_name("left", RobotTopic::joint_states), "rt/left/joint_states");
  EXPECT_EQ(topic_name("right", RobotTopic::uwb_ranges), "rt/right/uwb/ranges");
  EXPECT_EQ(topic_name("leader", RobotTopic::frame_broadcast), "rt/leader/leader_state");
  EXPECT_EQ(topic_name("f_12", RobotTopic::status), "rt/f_12/status");
  EXPECT_EQ(topic_name("left", RobotTopic::neighbor_state), "rt/left/neighbor_state");
  EXPECT_EQ(kClockTopic, "rt/clock");
  EXPECT_NO_THROW(require_ros_name("f_12", "--robot"));
  EXPECT_THROW(require_ros_name("12f", "--robot"), ParameterError);
  EXPECT_THROW(require_ros_name("left-1", "--robot"), ParameterError);
  EXPECT_THROW(require_ros_name("", "--robot"), ParameterError);
  EXPECT_THROW(require_ros_name("a" + std::string(64, 'b'), "--robot"), ParameterError);
  // A custom follower's bad name is refused by the formation itself, at its scenario key, before any DDS.
  Scenario scenario;
  scenario.formation.shape = FormationShape::custom;
  scenario.formation.followers = {{"ok", {-3.0, 0.0}, "leader"}, {"f-2", {-6.0, 0.0}, "ok"}};
  try {
    require_ros_names(plan_scenario(scenario));
    ADD_FAILURE() << "f-2 was accepted as a ROS 2 name";
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), "formation.followers[1].name");
    EXPECT_NE(std::string(error.what()).find("is not a robot name"), std::string::npos) << error.what();
  }
}

TEST(DdsNodes, ASilencedRobotIsRefused) {
  Scenario scenario;
  EXPECT_NO_THROW(require_node_faults(scenario));
  scenario.faults.silences.push_back({"left", 5.0});
  try {
    require_node_faults(scenario);
    ADD_FAILURE() << "a silence was accepted";
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), "faults.silences");
    EXPECT_NE(std::string(error.what()).find("simulated by formation run only"), std::string::npos) << error.what();
  }
}

TEST(DdsTime, RosTimeRoundTripsToTheNanosecond) {
  for (const double t : {0.0, 0.01, 0.1, 1.0, 12.345678901, 207.0, 206.99999999999}) {
    const TimeMsg time = to_ros_time(t);
    EXPECT_LT(time.nanosec, 1'000'000'000U);
    EXPECT_EQ(time.sec, static_cast<std::int32_t>(std::floor(t + 0.5e-9)));
    EXPECT_NEAR(*from_ros_time(time), t, 0.5e-9) << t;
  }
  EXPECT_FALSE(from_ros_time(TimeMsg{1, 1'000'000'000U}).has_value());
}

TEST(DdsTime, StepTimesFindTheStepOfAStamp) {
  const StepTimes times(sample_times(1.0, 0.01), 0.01);
  ASSERT_EQ(times.size(), 101U);
  EXPECT_EQ(times.index_of(0.0), 0U);
  EXPECT_EQ(times.index_of(*from_ros_time(to_ros_time(0.37))), 37U);
  EXPECT_EQ(times.index_of(1.0), 100U);
  EXPECT_FALSE(times.index_of(0.005).has_value()) << "between two steps";
  EXPECT_FALSE(times.index_of(1.01).has_value()) << "after the run";
  EXPECT_FALSE(times.index_of(-0.01).has_value());
  EXPECT_FALSE(times.index_of(kNaN).has_value());
}

TEST(DdsConversions, YawSurvivesTheQuaternion) {
  for (double yaw = -3.1; yaw <= 3.1; yaw += 0.1) {
    const auto q = yaw_to_quaternion(yaw);
    EXPECT_NEAR(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w, 1.0, 1e-15);
    EXPECT_NEAR(quaternion_to_yaw(q), yaw, 1e-12);
  }
}

TEST(DdsChecks, TwistWithinTheWheelLimitIsAcceptedOthersDropped) {
  const double base = 0.5;
  const double max_wheel = 2.5;
  const auto accepted = check_twist(make_twist({1.0, 2.0}), base, max_wheel);
  ASSERT_TRUE(accepted.ok());
  EXPECT_EQ(accepted.value.v, 1.0);
  EXPECT_EQ(accepted.value.omega, 2.0);
  // Fastest wheel |v| + |ω|·l/2: 2.0 + 2.0·0.25 = 2.5 is the limit; 2.6 is beyond it.
  EXPECT_TRUE(check_twist(make_twist({2.0, -2.0}), base, max_wheel).ok());
  EXPECT_EQ(check_twist(make_twist({2.1, -2.0}), base, max_wheel).reason, DropReason::out_of_range);
  EXPECT_EQ(check_twist(make_twist({kNaN, 0.0}), base, max_wheel).reason, DropReason::non_finite);
  TwistMsg sideways = make_twist({0.5, 0.0});
  sideways.linear.y = 0.3;
  EXPECT_EQ(check_twist(sideways, base, max_wheel).reason, DropReason::out_of_range);
  TwistMsg infinite = make_twist({0.5, 0.0});
  infinite.angular.x = std::numeric_limits<double>::infinity();
  EXPECT_EQ(check_twist(infinite, base, max_wheel).reason, DropReason::non_finite);
}

TEST(DdsChecks, JointStateRoundTripAndItsFaults) {
  JointStateBuffer buffer;
  const JointStateMsg msg = make_joint_state(0.25, {0.31, -0.42}, 0.1, buffer);
  const auto checked = check_joint_state(msg, 0.1, 2.5);
  ASSERT_TRUE(checked.ok());
  EXPECT_NEAR(checked.value.t, 0.25, 1e-9);
  EXPECT_NEAR(checked.value.value.left, 0.31, 1e-15);
  EXPECT_NEAR(checked.value.value.right, -0.42, 1e-15);

  JointStateMsg swapped = msg;
  char* names[2] = {buffer.names[1], buffer.names[0]};
  swapped.name._buffer = names;
  EXPECT_EQ(check_joint_state(swapped, 0.1, 2.5).reason, DropReason::malformed);
  JointStateMsg short_msg = msg;
  short_msg.velocity._length = 1;
  EXPECT_EQ(check_joint_state(short_msg, 0.1, 2.5).reason, DropReason::malformed);
  JointStateBuffer fast_buffer;
  EXPECT_EQ(check_joint_state(make_joint_state(0.0, {5.1, 0.0}, 0.1, fast_buffer), 0.1, 2.5).reason,
            DropReason::out_of_range);
  JointStateBuffer nan_buffer;
  EXPECT_EQ(check_joint_state(make_joint_state(0.0, {kNaN, 0.0}, 0.1, nan_buffer), 0.1, 2.5).reason,
            DropReason::non_finite);
  JointStateMsg bad_time = msg;
  bad_time.header.stamp.nanosec = 2'000'000'000U;
  EXPECT_EQ(check_joint_state(bad_time, 0.1, 2.5).reason, DropReason::malformed);
}

TEST(DdsChecks, UwbRangesNeedKnownUniqueAnchorsAndPlausibleRanges) {
  UwbRangesBuffer buffer;
  const auto check = [&](const std::vector<RangeMeasurement>& ranges) {
    return check_uwb_ranges(make_uwb_ranges(0.1, "left", ranges, buffer), "left", 1, 4, 200.0);
  };
  const std::vector<RangeMeasurement> good{{0, 12.0}, {2, 30.5}};
  const auto checked = check(good);
  ASSERT_TRUE(checked.ok());
  EXPECT_EQ(checked.value.value.tag, 0U);
  ASSERT_EQ(checked.value.value.ranges.size(), 2U);
  EXPECT_EQ(checked.value.value.ranges[1].anchor, 2U);
  EXPECT_EQ(checked.value.value.ranges[1].range_m, 30.5);
  EXPECT_TRUE(check({}).ok()) << "no anchor answered";
  EXPECT_EQ(check({{4, 1.0}}).reason, DropReason::malformed);
  EXPECT_EQ(check({{1, 1.0}, {1, 2.0}}).reason, DropReason::malformed);
  EXPECT_EQ(check({{1, -1.0}}).reason, DropReason::out_of_range);
  EXPECT_EQ(check({{1, 401.0}}).reason, DropReason::out_of_range);
  EXPECT_EQ(check({{1, kNaN}}).reason, DropReason::non_finite);
}

// With several uwb.tags the world sends one UwbRanges per tag, the tag in the frame_id; the same anchor
// may then answer every tag.
TEST(DdsChecks, UwbRangesNameOneOfTheRobotsTagsInTheirFrame) {
  UwbRangesBuffer buffer;
  const std::vector<RangeMeasurement> ranges{{1, 5.0}, {3, 7.0}};
  const auto tag2 = check_uwb_ranges(make_uwb_ranges(0.1, "left", ranges, buffer, 2), "left", 3, 4, 200.0);
  ASSERT_TRUE(tag2.ok());
  EXPECT_EQ(buffer.frame_id, "left/uwb_tag_2");
  EXPECT_EQ(tag2.value.value.tag, 2U);
  for (const RangeMeasurement& range : tag2.value.value.ranges) EXPECT_EQ(range.tag, 2U);
  EXPECT_EQ(check_uwb_ranges(make_uwb_ranges(0.1, "left", ranges, buffer, 3), "left", 3, 4, 200.0).reason,
            DropReason::malformed)
      << "a tag the scenario does not have";
  EXPECT_EQ(check_uwb_ranges(make_uwb_ranges(0.1, "right", ranges, buffer, 1), "left", 3, 4, 200.0).reason,
            DropReason::malformed)
      << "another robot's tag";
  UwbRangesMsg no_frame = make_uwb_ranges(0.1, "left", ranges, buffer);
  no_frame.header.frame_id = nullptr;
  EXPECT_EQ(check_uwb_ranges(no_frame, "left", 3, 4, 200.0).reason, DropReason::malformed);
}

// The tags' messages of a step arrive in any order; the step's ranges are in tag order, the order of the
// simulator's World::ranges, whatever the order of arrival, and complete once every tag is heard.
TEST(DdsChecks, StepRangesKeepTagOrderWhateverTheArrival) {
  const std::vector<TagRanges> tags{{0, {{0, 1.0, 0}, {2, 2.0, 0}}}, {1, {}}, {2, {{1, 3.0, 2}, {3, 4.0, 2}}}};
  std::vector<RangeMeasurement> expected;
  for (const TagRanges& tag : tags) expected.insert(expected.end(), tag.ranges.begin(), tag.ranges.end());
  std::vector<std::size_t> order{0, 1, 2};
  do {
    StepRanges step(3);
    for (std::size_t n = 0; n < order.size(); ++n) {
      EXPECT_FALSE(step.complete());
      step.add(tags[order[n]]);
    }
    EXPECT_TRUE(step.complete());
    ASSERT_EQ(step.ranges().size(), expected.size());
    for (std::size_t j = 0; j < expected.size(); ++j) {
      EXPECT_EQ(step.ranges()[j].tag, expected[j].tag);
      EXPECT_EQ(step.ranges()[j].anchor, expected[j].anchor);
      EXPECT_EQ(step.ranges()[j].range_m, expected[j].range_m);
    }
  } while (std::next_permutation(order.begin(), order.end()));
  StepRanges again(3);
  again.add(tags[2]);
  again.add({2, {{0, 9.0, 2}}});
  ASSERT_EQ(again.ranges().size(), 1U) << "a second message of a tag replaces the first";
  EXPECT_EQ(again.ranges()[0].range_m, 9.0);
}

// The faults both planar state messages refuse alike: a NaN field, a stamp that disagrees with the plan time
// (`later` is not the state's time) and an unwrapped heading.
template <typename Msg, typename State>
void expect_planar_state_faults(const State& state, Msg (*make)(const State&) noexcept,
                                Checked<State> (*check)(const Msg&) noexcept, double later) {
  Msg nan = make(state);
  nan.omega = kNaN;
  EXPECT_EQ(check(nan).reason, DropReason::non_finite);
  Msg inconsistent = make(state);
  inconsistent.plan_time = later;
  EXPECT_EQ(check(inconsistent).reason, DropReason::malformed);
  Msg unwrapped = make(state);
  unwrapped.pose.theta = -4.0;
  EXPECT_EQ(check(unwrapped).reason, DropReason::out_of_range);
}

TEST(DdsChecks, LeaderStateRoundTripAndItsFaults) {
  const FrameBroadcast state{3.5, {10.0, -4.0, 2.0}, 0.9, -0.05, 0.25, 0.01};
  const auto checked = check_frame_broadcast(make_frame_broadcast(state));
  ASSERT_TRUE(checked.ok());
  EXPECT_EQ(checked.value.t, 3.5);
  EXPECT_EQ(checked.value.pose.heading, 2.0);
  EXPECT_EQ(checked.value.alpha, 0.01);
  expect_planar_state_faults(state, make_frame_broadcast, check_frame_broadcast, 4.0);
  FrameBroadcastMsg nan_alpha = make_frame_broadcast(state);
  nan_alpha.alpha = kNaN;
  EXPECT_EQ(check_frame_broadcast(nan_alpha).reason, DropReason::non_finite);
  // Speeds and times in the past are RobotAgent's plausibility check, which every follower applies.
  FrameBroadcast fast = state;
  fast.v = 50.0;
  EXPECT_FALSE(plausible(fast, 0.0, 5.0, 20.0));
  EXPECT_FALSE(plausible(state, 4.0, 5.0, 20.0)) << "older than the last state used";
}

TEST(DdsChecks, NeighborStateRoundTripAndItsFaults) {
  const NeighborState state{2.5, {-3.0, 7.0, -1.0}, 0.8, 0.2, 0.04};
  const auto checked = check_neighbor_state(make_neighbor_state(state));
  ASSERT_TRUE(checked.ok());
  EXPECT_EQ(checked.value.t, 2.5);
  EXPECT_EQ(checked.value.pose.y, 7.0);
  EXPECT_EQ(checked.value.pose.heading, -1.0);
  EXPECT_EQ(checked.value.v, 0.8);
  EXPECT_EQ(checked.value.omega, 0.2);
  EXPECT_EQ(checked.value.position_std, 0.04);
  expect_planar_state_faults(state, make_neighbor_state, check_neighbor_state, 3.0);
  NeighborStateMsg nan_std = make_neighbor_state(state);
  nan_std.position_std = kNaN;
  EXPECT_EQ(check_neighbor_state(nan_std).reason, DropReason::non_finite);
  NeighborStateMsg negative = make_neighbor_state(state);
  negative.position_std = -0.01;
  EXPECT_EQ(check_neighbor_state(negative).reason, DropReason::out_of_range);
}

TEST(DdsChecks, StatusCarriesWhatTheSafetyFilterDid) {
  for (const SafetyAction action : {SafetyAction::none, SafetyAction::adjusted, SafetyAction::blocked}) {
    NodeStatus sent;
    sent.code = to_status_code(AgentStatus::tracking);
    sent.status = AgentStatus::tracking;
    sent.safety = action;
    sent.safety_change = {-0.25, 0.5};
    const auto received = check_status(make_status(1.0, sent));
    ASSERT_TRUE(received.ok());
    EXPECT_EQ(received.value.value.safety, action);
    EXPECT_EQ(received.value.value.safety_change.v, -0.25);
    EXPECT_EQ(received.value.value.safety_change.omega, 0.5);
  }
  RobotStatusMsg unknown = make_status(1.0, NodeStatus{});
  unknown.safety = 3;
  EXPECT_EQ(check_status(unknown).reason, DropReason::malformed);
  RobotStatusMsg nan = make_status(1.0, NodeStatus{});
  nan.safety_change.angular.z = kNaN;
  EXPECT_EQ(check_status(nan).reason, DropReason::non_finite);
}

TEST(DdsChecks, StatusCodesMapBothWays) {
  for (const AgentStatus status :
       {AgentStatus::tracking, AgentStatus::holding, AgentStatus::parent_lost, AgentStatus::waiting_for_parent}) {
    NodeStatus sent;
    sent.code = to_status_code(status);
    sent.status = status;
    sent.command = {0.5, -0.1};
    sent.dropped_messages = 7;
    const auto received = check_status(make_status(1.0, sent));
    ASSERT_TRUE(received.ok());
    EXPECT_EQ(received.value.value.status, status);
    EXPECT_EQ(received.value.value.dropped_messages, 7U);
    EXPECT_EQ(received.value.value.command.v, 0.5);
  }
  RobotStatusMsg unknown = make_status(1.0, NodeStatus{});
  unknown.status = 99;
  EXPECT_EQ(check_status(unknown).reason, DropReason::malformed);
}

TEST(DdsChecks, DropCountersCountByReason) {
  DropCounters counters;
  counters.record(DropReason::none);
  counters.record(DropReason::stale);
  counters.record(DropReason::stale);
  counters.record(DropReason::non_finite);
  EXPECT_EQ(counters.total(), 3U);
  EXPECT_EQ(counters.count(DropReason::stale), 2U);
  EXPECT_EQ(counters.to_json()["stale"], 2);
  EXPECT_EQ(counters.to_json()["total"], 3);
  EXPECT_FALSE(counters.to_json().contains("future"));
}

TEST(DdsPlanGraph, DepthsFollowersAndRangingPeriod) {
  Scenario scenario;
  scenario.formation.shape = FormationShape::column;
  scenario.formation.count = 3;
  scenario.leader.start = {0.0, 0.0, 0.0};  // a short straight run plans quickly
  scenario.leader.goal = {20.0, 0.0, 0.0};
  const Plan plan = plan_scenario(scenario);
  ASSERT_EQ(plan.robots.size(), 4U);
  // A column: whatever the leader of each follower, its depth is one more than its leader's.
  for (std::size_t i = 1; i < plan.robots.size(); ++i) {
    const std::optional<std::size_t> parent = plan.index_of(plan.robots[i].parent);
    ASSERT_TRUE(parent.has_value()) << plan.robots[i].name;
    EXPECT_EQ(plan.parent_of(i), parent) << plan.robots[i].name;
    EXPECT_EQ(plan.depth_of(i), plan.depth_of(*parent) + 1);
  }
  EXPECT_EQ(plan.depth_of(0), 0U);
  std::size_t followers = 0;
  for (std::size_t i = 0; i < plan.robots.size(); ++i) followers += plan.children_of(i).size();
  EXPECT_EQ(followers, 3U);
  EXPECT_EQ(ranging_period(scenario), 10U) << "10 Hz UWB at dt = 0.01 s";
}

TEST(DdsConfig, TheLoopbackConfigurationShips) {
  const std::filesystem::path config = shipped_dds_config();
  ASSERT_FALSE(config.empty());
  EXPECT_TRUE(std::filesystem::exists(config));
  EXPECT_EQ(config.filename(), "cyclonedds-loopback.xml");
  const std::filesystem::path host = shipped_dds_config(NetworkMode::host);
  ASSERT_FALSE(host.empty());
  EXPECT_EQ(host.filename(), "cyclonedds-host.xml");
  std::ifstream in(host);
  std::ostringstream text;
  text << in.rdbuf();
  EXPECT_EQ(parse_port_mapping(text.str()).largest_domain(), 231U) << "the same ports as the loopback file";
}

/// --network: the mode's file, plus the default interface (loopback: without multicast) when the host
/// has one; the user's CYCLONEDDS_URI wins; an unknown mode is refused with its name.
TEST(DdsConfig, NetworkModesChooseTheirConfiguration) {
  EXPECT_EQ(parse_network_mode("loopback"), NetworkMode::loopback);
  EXPECT_EQ(parse_network_mode("host"), NetworkMode::host);
  try {
    static_cast<void>(parse_network_mode("lan"));
    ADD_FAILURE() << "lan accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_STREQ(error.what(), "--network lan: not a network mode (loopback or host)");
  }
  for (const NetworkMode mode : {NetworkMode::loopback, NetworkMode::host}) {
    const std::string file = "file://" + std::filesystem::absolute(shipped_dds_config(mode)).string();
    EXPECT_EQ(dds_config_uri(mode, false), file);
    const std::string with_interface = dds_config_uri(mode, true);
    EXPECT_EQ(with_interface.rfind(file + ",<CycloneDDS", 0), 0U) << with_interface;
    EXPECT_EQ(with_interface.find(',', file.size() + 1), std::string::npos)
        << "Cyclone splits CYCLONEDDS_URI at commas";
    EXPECT_NE(with_interface.find("autodetermine=\"true\""), std::string::npos);
    EXPECT_EQ(with_interface.find("multicast=\"false\"") != std::string::npos, mode == NetworkMode::loopback);
    EXPECT_EQ(port_mapping_of_uri(with_interface).largest_domain(), 231U);
  }
  const std::string saved = std::getenv("CYCLONEDDS_URI") != nullptr ? std::getenv("CYCLONEDDS_URI") : "";
  std::string chosen;
  setenv("CYCLONEDDS_URI", "file:///elsewhere.xml", 1);
  EXPECT_EQ(dds_config_in_use(NetworkMode::host, chosen), "file:///elsewhere.xml");
  EXPECT_NE(chosen.find("--network does not apply"), std::string::npos) << chosen;
  unsetenv("CYCLONEDDS_URI");
  EXPECT_EQ(dds_config_in_use(NetworkMode::host, chosen), dds_config_uri(NetworkMode::host, has_network_interface()));
  EXPECT_NE(chosen.find("cyclonedds-host.xml (--network host"), std::string::npos) << chosen;
  if (!saved.empty()) setenv("CYCLONEDDS_URI", saved.c_str(), 1);
}

/// The highest port of a domain is PB + DG·domain + d3 + PG·MaxAutoParticipantIndex (Cyclone DDS's
/// port mapping); a domain whose ports pass 65535 is refused with the port and the largest domain.
TEST(DdsConfig, DomainsWhosePortsPass65535AreRefused) {
  const DdsPortMapping defaults;
  EXPECT_EQ(defaults.highest_port(0), 7400U + 11U + 2U * 9U);
  EXPECT_EQ(defaults.largest_domain(), 232U);

  std::ifstream in(shipped_dds_config());
  std::ostringstream text;
  text << in.rdbuf();
  const DdsPortMapping shipped = parse_port_mapping(text.str());
  EXPECT_EQ(shipped.max_participant_index, 100U) << "config/cyclonedds-loopback.xml's MaxAutoParticipantIndex";
  EXPECT_EQ(shipped.base, 7400U);
  EXPECT_EQ(shipped.highest_port(231), 7400U + 250U * 231U + 11U + 2U * 100U);
  EXPECT_EQ(shipped.highest_port(232), 65611U);
  EXPECT_EQ(shipped.largest_domain(), 231U);
  EXPECT_NO_THROW(require_domain_fits(231, shipped, "--domain 231"));
  try {
    require_domain_fits(232, shipped, "--domain 232");
    ADD_FAILURE() << "domain 232 accepted";
  } catch (const std::runtime_error& error) {
    const std::string what = error.what();
    EXPECT_EQ(what.rfind("--domain 232: domain 232 needs UDP port 65611", 0), 0U) << what;
    EXPECT_NE(what.find("the largest domain that fits is 231"), std::string::npos) << what;
  }

  // Comments are skipped, namespaced and spaced elements read, the rest keeps the defaults; the
  // largest of several domain sections counts.
  const DdsPortMapping parsed = parse_port_mapping(
      "<!-- <MaxAutoParticipantIndex>999</MaxAutoParticipantIndex> -->"
      "<cdds:Domain Id=\"0\"><cdds:Discovery><cdds:MaxAutoParticipantIndex> 20 </cdds:MaxAutoParticipantIndex>"
      "<Ports><BasePort>10000</BasePort><DomainGain>100</DomainGain></Ports></cdds:Discovery></cdds:Domain>"
      "<Domain Id=\"1\"><Discovery><MaxAutoParticipantIndex>30</MaxAutoParticipantIndex></Discovery></Domain>");
  EXPECT_EQ(parsed.max_participant_index, 30U);
  EXPECT_EQ(parsed.base, 10000U);
  EXPECT_EQ(parsed.domain_gain, 100U);
  EXPECT_EQ(parsed.participant_gain, 2U);
  EXPECT_EQ(parsed.largest_domain(), (65535U - 10000U - 11U - 60U) / 100U);

  // A configuration in which not even domain 0 fits.
  DdsPortMapping huge;
  huge.base = 65000;
  huge.max_participant_index = 1000;
  EXPECT_FALSE(huge.largest_domain().has_value());
  EXPECT_THROW(require_domain_fits(0, huge, "--domain 0"), std::runtime_error);

  // One participant index per process: the shipped configuration's 101 indices hold the world and
  // 100 robots; one more, or more than a host runs, is refused before any process starts.
  EXPECT_NO_THROW(require_processes_fit(101, shipped));
  try {
    require_processes_fit(112, shipped);
    ADD_FAILURE() << "112 processes accepted with 101 participant indices";
  } catch (const std::runtime_error& error) {
    const std::string what = error.what();
    EXPECT_EQ(
        what.rfind(
            "launch: 112 processes (the world and 111 for the robots) need as many DDS participant indices, and ", 0),
        0U)
        << what;
    EXPECT_NE(what.find("allows 101 (MaxAutoParticipantIndex 100); raise Discovery/MaxAutoParticipantIndex in a "
                        "configuration given by CYCLONEDDS_URI, run several followers per process "
                        "(--robots-per-process), or use `formation run`"),
              std::string::npos)
        << what;
  }
  DdsPortMapping wide = shipped;
  wide.max_participant_index = 100000;
  EXPECT_NO_THROW(require_processes_fit(kMaxLaunchProcesses, wide));
  try {
    require_processes_fit(50001, wide);
    ADD_FAILURE() << "50001 processes accepted";
  } catch (const std::runtime_error& error) {
    EXPECT_STREQ(error.what(),
                 "launch: 50001 processes (the world and 50000 for the robots), at most 256 run on one host; run "
                 "several followers per process (--robots-per-process) or simulate a formation this large in one "
                 "process with `formation run`");
  }

  // Over shared memory iceoryx ends a process past its publishers, subscribers or listener events; launch
  // refuses first: 63 robots fit (506 publishers, 253 events in the world's listener), 29 with the filter.
  EXPECT_NO_THROW(require_shared_memory_fits(63, false));
  EXPECT_NO_THROW(require_shared_memory_fits(29, true));
  const auto refusal = [](std::size_t robots, bool safety, std::size_t per_process = 1) {
    try {
      require_shared_memory_fits(robots, safety, per_process);
    } catch (const std::runtime_error& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refusal(64, false),
            "launch: 64 robots over shared memory (FORMATION_DDS_SHARED_MEMORY=1) need 514 iceoryx publishers, and "
            "iceoryx allows 512; unset FORMATION_DDS_SHARED_MEMORY to launch them over UDP");
  EXPECT_EQ(refusal(30, true),
            "launch: 30 robots with the safety filter over shared memory (FORMATION_DDS_SHARED_MEMORY=1) need 1080 "
            "iceoryx subscribers, and iceoryx allows 1024; unset FORMATION_DDS_SHARED_MEMORY to launch them over UDP");
  // A process of several followers has one listener for all their readers: 8 of 29 robots with the filter
  // (8 x 31 + 1 = 249 events), 28 without it (85).
  EXPECT_EQ(refusal(29, true, 8), "accepted");
  EXPECT_EQ(refusal(63, false, 62), "accepted");
  EXPECT_EQ(refusal(29, true, 9),
            "launch: 29 robots with the safety filter over shared memory (FORMATION_DDS_SHARED_MEMORY=1) need 280 "
            "iceoryx events in the listener of a process of 9 followers, and iceoryx allows 256; unset "
            "FORMATION_DDS_SHARED_MEMORY to launch them over UDP");

  // CYCLONEDDS_URI: a readable file (file:// or not), inline XML, or the defaults.
  EXPECT_EQ(port_mapping_of_uri("file://" + shipped_dds_config().string()).max_participant_index, 100U);
  EXPECT_EQ(port_mapping_of_uri(shipped_dds_config().string()).largest_domain(), 231U);
  EXPECT_EQ(port_mapping_of_uri("file:///nonexistent/cyclonedds.xml").max_participant_index, 9U);
  EXPECT_EQ(port_mapping_of_uri("<CycloneDDS><Domain><Discovery><MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>"
                                "</Discovery></Domain></CycloneDDS>")
                .max_participant_index,
            50U);
}

/// `launch --robots-per-process N`: the leader alone, then every follower once, in plan order, N to a process.
TEST(DdsLaunch, ProcessGroupsHoldEveryFollowerOnceInPlanOrder) {
  const Plan base = plan_scenario(Scenario{});
  for (std::size_t robots = 1; robots <= 9; ++robots) {
    Plan plan = base;  // only the robots' names and order matter
    plan.robots.resize(robots, base.robots.back());
    for (std::size_t i = 0; i < robots; ++i) plan.robots[i].name = "r" + std::to_string(i);
    for (std::size_t per = 1; per <= 10; ++per) {
      SCOPED_TRACE(std::to_string(robots) + " robots, " + std::to_string(per) + " per process");
      const std::vector<ProcessGroup> groups = process_groups(plan, per);
      ASSERT_FALSE(groups.empty());
      EXPECT_EQ(groups.front().name, "r0");
      EXPECT_EQ(groups.front().robots, std::vector<std::size_t>{0});
      std::vector<std::size_t> order;
      for (std::size_t g = 1; g < groups.size(); ++g) {
        EXPECT_GE(groups[g].robots.size(), 1U);
        EXPECT_LE(groups[g].robots.size(), per);
        if (g + 1 < groups.size()) {
          EXPECT_EQ(groups[g].robots.size(), per) << "only the last may have fewer";
        }
        EXPECT_EQ(groups[g].name,
                  per == 1 ? plan.robots[groups[g].robots.front()].name : "followers-" + std::to_string(g));
        order.insert(order.end(), groups[g].robots.begin(), groups[g].robots.end());
      }
      std::vector<std::size_t> expected(robots - 1);
      for (std::size_t i = 0; i < expected.size(); ++i) expected[i] = i + 1;
      EXPECT_EQ(order, expected);
      EXPECT_EQ(groups.size(), 1 + (robots - 1 + per - 1) / per);
    }
  }
}

/// `node leader|follower --robot ...`: every name a robot of the plan, once, of the role's kind; refused
/// before any DDS entity exists, naming the robot.
TEST(DdsLaunch, NodeRefusesRobotsItCannotRun) {
  const Scenario scenario;
  const Plan plan = plan_scenario(scenario);  // leader, left, right
  const NodeOptions options;
  std::ostringstream log;
  const auto refusal = [&](const std::vector<std::string>& robots, Role role) {
    try {
      static_cast<void>(run_robots(scenario, plan, robots, role, options, log));
    } catch (const ParameterError& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refusal({}, Role::follower), "--robot: a follower node needs the name of its robot");
  EXPECT_EQ(refusal({"left", "bob"}, Role::follower),
            "--robot: \"bob\" is not a robot of this scenario (robots: leader, left, right)");
  EXPECT_EQ(refusal({"left", "right", "left"}, Role::follower), "--robot: \"left\" is named twice");
  EXPECT_EQ(refusal({"left", "leader"}, Role::follower),
            "--robot: \"leader\" is the formation's leader: run it as `node leader`");
  EXPECT_EQ(refusal({"leader", "left"}, Role::leader),
            "--robot: \"left\" is a follower; the formation's leader is \"leader\" (`node leader` runs it alone)");
  EXPECT_EQ(refusal({"left"}, Role::world), "role: the world is not a robot");
  EXPECT_TRUE(log.str().empty());
  // An emulated link is one robot's: its schedule of held samples is kept by that robot's waits.
  NodeOptions linked;
  linked.link = parse_link("loss=0.1");
  try {
    static_cast<void>(run_robots(scenario, plan, {"left", "right"}, Role::follower, linked, log));
    ADD_FAILURE() << "two robots behind an emulated link accepted";
  } catch (const ParameterError& error) {
    EXPECT_STREQ(error.what(), "--link: emulates the link of a process of one robot; give --robot one robot (2 given)");
  }
}

/// A run id is what USER_DATA's key=value; pairs can carry: letters, digits, '_' and '-', at most 64.
TEST(DdsRunId, OnlyUserDataSafeIdsAreAccepted) {
  for (const std::string& run :
       std::vector<std::string>{"", "a", "6d89293310e2c2a3", "lab_2-B", std::string(kMaxRunIdLength, 'x')}) {
    EXPECT_NO_THROW(require_valid_run_id(run, "--run-id")) << run;
  }
  const auto message = [](const std::string& run) {
    try {
      require_valid_run_id(run, "--run-id");
    } catch (const std::invalid_argument& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message("a;b"), "--run-id: \"a;b\" is not a run id (at most 64 letters, digits, '_' and '-')");
  EXPECT_EQ(message("k=v"), "--run-id: \"k=v\" is not a run id (at most 64 letters, digits, '_' and '-')");
  EXPECT_EQ(message("run 1"), "--run-id: \"run 1\" is not a run id (at most 64 letters, digits, '_' and '-')");
  EXPECT_EQ(message(std::string(65, 'y')),
            "--run-id: \"" + std::string(64, 'y') + "...\" is not a run id (at most 64 letters, digits, '_' and '-')");
  EXPECT_NE(new_run_id(), new_run_id());
  EXPECT_EQ(new_run_id().size(), 16U);
  EXPECT_NO_THROW(require_valid_run_id(new_run_id(), "new_run_id"));
}

/// USER_DATA's pairs as rmw_dds_common's parse_key_value reads them: any order, the first of a key.
TEST(DdsRunId, UserDataValuesAreFoundByKey) {
  EXPECT_EQ(user_data_value("typehash=RIHS01_ab;formation_run=x1;", "formation_run"), "x1");
  EXPECT_EQ(user_data_value("formation_run=;typehash=RIHS01_ab;", "formation_run"), "");
  EXPECT_EQ(user_data_value("typehash=RIHS01_ab;", "formation_run"), std::nullopt);
  EXPECT_EQ(user_data_value("formation_runner=2;formation_run=3", "formation_run"), "3");
  EXPECT_EQ(user_data_value("", "formation_run"), std::nullopt);
  EXPECT_EQ(user_data_value(";;=;formation_run", "formation_run"), std::nullopt);
}

/// Within one process: a writer of run a is heard by a reader of run a and by one of no run (a ROS 2
/// tool), not by one of run b, which counts what it ignored; a writer of no run (a ROS 2 node) is
/// heard by every reader. matched() counts the same way, readers' and writers' alike.
TEST(DdsRunId, ReadersHearTheirRunAndWritersOfNoRun) {
  const std::uint32_t domain = 1 + static_cast<std::uint32_t>((getpid() * 13 + 5) % 200);
  Participant a(domain, "a");
  Participant b(domain, "b");
  Participant tool(domain);
  const std::string topic = topic_name("r", RobotTopic::cmd_vel);
  Writer<TwistMsg> from_a(a, topic, QosProfile::ros_default);
  Writer<TwistMsg> from_tool(tool, topic, QosProfile::ros_default);
  Reader<TwistMsg> in_a(a, topic, QosProfile::ros_default);
  Reader<TwistMsg> in_b(b, topic, QosProfile::ros_default);
  Reader<TwistMsg> in_tool(tool, topic, QosProfile::ros_default);
  // Discovery: every reader matches the writers of the other participants (not its own: ignorelocal).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline &&
         (from_a.matched() < 1 || from_tool.matched() < 2 || in_a.matched() < 1 || in_b.matched() < 1 ||
          in_tool.matched() < 1)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(from_a.matched(), 1U) << "the tool's reader; b's is not counted";
  EXPECT_EQ(from_tool.matched(), 2U) << "a's and b's readers";
  EXPECT_EQ(in_a.matched(), 1U) << "the tool's writer";
  EXPECT_EQ(in_b.matched(), 1U) << "the tool's writer only";
  EXPECT_EQ(in_tool.matched(), 1U) << "a's writer (b has none)";

  constexpr int kEach = 5;
  for (int i = 0; i < kEach; ++i) {
    ASSERT_TRUE(from_a.write(make_twist({1.0, 0.0})));
    ASSERT_TRUE(from_tool.write(make_twist({2.0, 0.0})));
  }
  std::map<std::string, std::map<double, int>> heard;
  const auto take = [&] {
    in_a.take_each([&](const TwistMsg& msg) { ++heard["a"][msg.linear.x]; });
    in_b.take_each([&](const TwistMsg& msg) { ++heard["b"][msg.linear.x]; });
    in_tool.take_each([&](const TwistMsg& msg) { ++heard["tool"][msg.linear.x]; });
  };
  while (std::chrono::steady_clock::now() < deadline &&
         (heard["a"][2.0] < kEach || heard["b"][2.0] < kEach || heard["tool"][1.0] < kEach ||
          in_b.other_run_samples() < kEach)) {
    take();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  take();
  EXPECT_EQ(heard["a"], (std::map<double, int>{{2.0, kEach}}));
  EXPECT_EQ(heard["b"], (std::map<double, int>{{2.0, kEach}}));
  EXPECT_EQ(heard["tool"], (std::map<double, int>{{1.0, kEach}}));
  EXPECT_EQ(in_b.other_run_samples(), static_cast<std::uint64_t>(kEach));
  EXPECT_EQ(in_a.other_run_samples(), 0U);
  EXPECT_EQ(in_tool.other_run_samples(), 0U);
}

}  // namespace
}  // namespace formation::dds

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  // Loopback only, whatever the machine's network.
  if (std::getenv("CYCLONEDDS_URI") == nullptr) {
    const std::filesystem::path config = formation::dds::shipped_dds_config();
    if (!config.empty()) setenv("CYCLONEDDS_URI", ("file://" + config.string()).c_str(), 1);
  }
  return RUN_ALL_TESTS();
}
