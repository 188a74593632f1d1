// A robot's measurements read from a recording (`formation localize --recording`): recordings made here
// with the MCAP writer and CDR bytes encoded by hand from the message definitions (XCDR1, little-endian),
// independently of the DDS runtime; the tags from the frames, the wheel speeds in m/s, the run's step
// times to the bit; and every refusal, naming the file, the record's offset and the message.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "formation/io/recording_log.hpp"
#include "formation/record/mcap_writer.hpp"

namespace formation::io {
namespace {

// XCDR1 little-endian: the CDR_LE header, each primitive aligned to its size from the body's start.
class CdrWriter {
 public:
  CdrWriter() : bytes_{'\0', '\1', '\0', '\0'} {}
  template <typename T>
  CdrWriter& put(T value) {
    while ((bytes_.size() - 4) % sizeof(T) != 0) bytes_.push_back('\0');
    char raw[sizeof(T)];
    std::memcpy(raw, &value, sizeof(T));
    bytes_.append(raw, sizeof(T));
    return *this;
  }
  CdrWriter& str(const std::string& text) {
    put(static_cast<std::uint32_t>(text.size() + 1));
    bytes_ += text;
    bytes_.push_back('\0');
    return *this;
  }
  CdrWriter& header(std::int32_t sec, std::uint32_t nanosec, const std::string& frame) {
    return put(sec).put(nanosec).str(frame);
  }
  [[nodiscard]] const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
};

std::string joint_state(std::int32_t sec, std::uint32_t nanosec, double left, double right) {
  CdrWriter w;
  w.header(sec, nanosec, "base_link").put(std::uint32_t{2}).str("left_wheel_joint").str("right_wheel_joint");
  w.put(std::uint32_t{0}).put(std::uint32_t{2}).put(left).put(right).put(std::uint32_t{0});
  return w.bytes();
}

std::string uwb_ranges(std::int32_t sec, std::uint32_t nanosec, const std::string& frame,
                       const std::vector<std::pair<std::uint32_t, double>>& ranges) {
  CdrWriter w;
  w.header(sec, nanosec, frame).put(static_cast<std::uint32_t>(ranges.size()));
  for (const auto& [anchor, range] : ranges) w.put(anchor).put(range);
  return w.bytes();
}

struct Message {
  std::string topic;
  std::string bytes;
};

std::filesystem::path record(const std::vector<Message>& messages) {
  const auto path =
      std::filesystem::temp_directory_path() / ("formation_recording_log_" + std::to_string(getpid()) + ".mcap");
  record::McapWriter writer(path, {});
  const std::uint16_t joints = writer.add_schema("sensor_msgs/msg/JointState", "ros2msg", "");
  const std::uint16_t uwb = writer.add_schema("formation_msgs/msg/UwbRanges", "ros2msg", "");
  std::map<std::string, std::uint16_t> channels;
  for (const Message& m : messages) {
    if (channels.count(m.topic) != 0) continue;
    const bool is_joints = m.topic.ends_with("/joint_states");
    channels[m.topic] = writer.add_channel(is_joints ? joints : uwb, m.topic, "cdr", {});
  }
  for (const Message& m : messages) {
    EXPECT_TRUE(writer.write(channels[m.topic], 0, 0,
                             {reinterpret_cast<const std::byte*>(m.bytes.data()), m.bytes.size()}));
  }
  writer.close();
  return path;
}

Scenario two_tags() {
  Scenario s;
  s.uwb.tags = {{0.2, 0.0, 0.3}, {-0.2, 0.0, 0.3}};
  s.ekf.update = UwbUpdate::ranges;
  s.motor.nominal.wheel_radius = 0.1;
  return s;
}

std::string refusal(const std::vector<Message>& messages, const std::string& robot = "") {
  const auto path = record(messages);
  try {
    static_cast<void>(read_recording_log(path.string(), robot, two_tags(), {}));
  } catch (const LogFileError& error) {
    std::filesystem::remove(path);
    return std::string(error.what()).substr(path.string().size());
  }
  std::filesystem::remove(path);
  return "";
}

TEST(RecordingLog, ReadsARobotsRangesByTagAndItsWheelSpeeds) {
  const std::vector<Message> messages{
      {"/r1/joint_states", joint_state(0, 0, 0.0, 0.0)},
      {"/r1/uwb/ranges", uwb_ranges(0, 0, "r1/uwb_tag", {{0, 3.0}, {2, 4.5}})},
      {"/r1/uwb/ranges", uwb_ranges(0, 0, "r1/uwb_tag_1", {{1, 5.0}})},
      {"/r2/uwb/ranges", uwb_ranges(0, 0, "r2/uwb_tag", {{3, 1.0}})},
      {"/r1/joint_states", joint_state(0, 300'000'000, 2.0, -1.0)},
      {"/r1/uwb/ranges", uwb_ranges(0, 300'000'000, "r1/uwb_tag", {})},
      {"/r1/uwb/ranges", uwb_ranges(1, 250'000'000, "r1/uwb_tag", {{3, 2.0}})},
  };
  const auto path = record(messages);
  // 3 × 0.1 is 0.30000000000000004: a run's step time, which its stamp (0 s, 300000000 ns) stands for.
  const std::vector<double> steps{0.0, 0.1, 0.2, 3 * 0.1};
  const RecordingLog log = read_recording_log(path.string(), "", two_tags(), steps);
  EXPECT_EQ(log.robot, "r1");
  EXPECT_EQ(log.robots, (std::vector<std::string>{"r1", "r2"}));
  ASSERT_EQ(log.odometry.size(), 2U);
  EXPECT_EQ(log.odometry[1].t, 3 * 0.1);
  EXPECT_DOUBLE_EQ(log.odometry[1].v_left, 0.2);
  EXPECT_DOUBLE_EQ(log.odometry[1].v_right, -0.1);
  ASSERT_EQ(log.ranges.size(), 4U);
  EXPECT_EQ(log.ranges[1].anchor, 2U);
  EXPECT_EQ(log.ranges[1].tag, 0U);
  EXPECT_EQ(log.ranges[2].tag, 1U);
  EXPECT_EQ(log.ranges[2].range, 5.0);
  EXPECT_EQ(log.ranges[3].t, 1.25);  // no step of the run: the stamp's own seconds

  const RecordingLog other = read_recording_log(path.string(), "r2", two_tags(), steps);
  EXPECT_EQ(other.robot, "r2");
  EXPECT_TRUE(other.odometry.empty());
  ASSERT_EQ(other.ranges.size(), 1U);
  EXPECT_EQ(other.ranges[0].anchor, 3U);
  std::filesystem::remove(path);
}

TEST(RecordingLog, RefusesWhatCannotBeReplayedNamingTheMessage) {
  const Message ok{"/r1/uwb/ranges", uwb_ranges(0, 0, "r1/uwb_tag", {{0, 3.0}})};
  EXPECT_EQ(refusal({ok}, "r9"), ": no robot r9 in the recording (it holds r1)");
  EXPECT_EQ(refusal({{"/r1/joint_states", joint_state(0, 0, 0.0, 0.0)}}), ": /r1/uwb/ranges holds no ranges");
  EXPECT_EQ(refusal({}), ": no robot's /uwb/ranges or /joint_states in the recording");
  // A message in a chunk is refused at the chunk's offset: after the header, two schemas and the channel.
  const std::string at = ": offset 194: /r1/uwb/ranges message 0: ";
  EXPECT_EQ(refusal({{"/r1/uwb/ranges", uwb_ranges(0, 0, "r1/uwb_tag", {{9, 3.0}})}}),
            at + "anchor 9 is not an anchor index of uwb.anchors (4 of them)");
  EXPECT_EQ(refusal({{"/r1/uwb/ranges", uwb_ranges(0, 0, "r1/uwb_tag", {{1, -3.0}})}}),
            at + "range -3 m is not a distance");
  EXPECT_EQ(refusal({{"/r1/uwb/ranges", uwb_ranges(0, 0, "r1/uwb_tag_2", {{1, 3.0}})}}),
            at + "frame_id \"r1/uwb_tag_2\" is not a tag of uwb.tags (2 of them: r1/uwb_tag or r1/uwb_tag_<k>)");
  EXPECT_EQ(refusal({{"/r1/uwb/ranges", uwb_ranges(0, 0, "r1/uwb_tag", {{1, 3.0}}).substr(0, 30)}}),
            at + "the message ends inside ranges");
  EXPECT_EQ(refusal({{"/r1/uwb/ranges", uwb_ranges(0, 2'000'000'000, "r1/uwb_tag", {})}}),
            at + "header.stamp.nanosec 2000000000 is over 999999999");
  EXPECT_EQ(refusal({ok, {"/r1/uwb/ranges", uwb_ranges(-1, 0, "r1/uwb_tag", {})}}),
            ": offset 194: /r1/uwb/ranges message 1: its stamp -1 s is before the previous one's 0");
  std::string big_endian = ok.bytes;
  big_endian[1] = '\0';
  EXPECT_EQ(refusal({{"/r1/uwb/ranges", big_endian}}), at + "encapsulation 0 is not CDR_LE (1)");
  EXPECT_EQ(refusal({ok, {"/r1/joint_states", joint_state(0, 0, std::numeric_limits<double>::quiet_NaN(), 0.0)}}),
            ": offset 238: /r1/joint_states message 0: a wheel speed is not finite");  // two channels before
}

}  // namespace
}  // namespace formation::io
