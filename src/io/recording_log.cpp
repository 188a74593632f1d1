#include "formation/io/recording_log.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <type_traits>
#include <utility>

#include "formation/io/plan_output.hpp"
#include "formation/planning/plan.hpp"
#include "formation/planning/trajectory.hpp"
#include "formation/record/mcap_reader.hpp"

namespace formation::io {

namespace {

constexpr std::string_view kJointStates = "/joint_states";
constexpr std::string_view kUwbRanges = "/uwb/ranges";
constexpr std::string_view kJointStateType = "sensor_msgs/msg/JointState";
constexpr std::string_view kUwbRangesType = "formation_msgs/msg/UwbRanges";
constexpr std::string_view kLeftJoint = "left_wheel_joint";
constexpr std::string_view kRightJoint = "right_wheel_joint";
constexpr std::string_view kTagFrame = "/uwb_tag";

// What a message cannot be decoded as: the caller adds where.
struct DecodeError {
  std::string what;
};

// XCDR1 little-endian, as rmw_cyclonedds writes it: the 4-byte encapsulation header, then the body with each
// primitive aligned to its size (8 for a double) from the body's start.
class Cdr {
 public:
  explicit Cdr(std::span<const std::byte> bytes) : bytes_(bytes) {
    if (bytes_.size() < 4) throw DecodeError{"shorter than the CDR header"};
    const auto kind = static_cast<unsigned>(bytes_[1]) | (static_cast<unsigned>(bytes_[0]) << 8U);
    if (kind != 0x0001U) throw DecodeError{"encapsulation " + std::to_string(kind) + " is not CDR_LE (1)"};
    at_ = 4;
  }
  template <typename T>
  T get(std::string_view field) {
    align(sizeof(T));
    need(sizeof(T), field);
    std::uint64_t bits = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) bits |= std::uint64_t{static_cast<unsigned char>(bytes_[at_ + i])} << (8 * i);
    at_ += sizeof(T);
    if constexpr (std::is_same_v<T, double>) {
      double value = 0.0;
      std::memcpy(&value, &bits, sizeof value);
      return value;
    } else {
      return static_cast<T>(bits);
    }
  }
  std::string string(std::string_view field) {
    const auto length = get<std::uint32_t>(field);
    need(length, field);
    if (length == 0 || static_cast<char>(bytes_[at_ + length - 1]) != '\0')
      throw DecodeError{std::string(field) + " is not a NUL-terminated string"};
    std::string out(reinterpret_cast<const char*>(bytes_.data() + at_), length - 1);
    at_ += length;
    return out;
  }
  /// A sequence's length, bounded by the bytes left (each element at least `element` bytes).
  std::size_t length(std::string_view field, std::size_t element) {
    const auto n = get<std::uint32_t>(field);
    if (n > (bytes_.size() - at_) / element)
      throw DecodeError{std::string(field) + " has " + std::to_string(n) + " elements, more than the message holds"};
    return n;
  }
  std::vector<double> doubles(std::string_view field) {
    const std::size_t n = length(field, sizeof(double));
    std::vector<double> out(n);
    for (double& value : out) value = get<double>(field);
    return out;
  }

 private:
  void align(std::size_t n) {
    const std::size_t body = at_ - 4;
    at_ += (n - body % n) % n;
  }
  void need(std::size_t n, std::string_view field) const {
    if (at_ > bytes_.size() || n > bytes_.size() - at_) throw DecodeError{"the message ends inside " + std::string(field)};
  }

  std::span<const std::byte> bytes_;
  std::size_t at_{0};
};

struct Stamp {
  std::int32_t sec;
  std::uint32_t nanosec;
};

Stamp header(Cdr& cdr, std::string& frame_id) {
  const auto sec = cdr.get<std::int32_t>("header.stamp.sec");
  const auto nanosec = cdr.get<std::uint32_t>("header.stamp.nanosec");
  if (nanosec >= 1'000'000'000U) throw DecodeError{"header.stamp.nanosec " + std::to_string(nanosec) + " is over 999999999"};
  frame_id = cdr.string("header.frame_id");
  return {sec, nanosec};
}

// The ROS time of t as rmw writes a double (to_ros_time in dds/messages.cpp): whole seconds and rounded ns.
Stamp ros_time(double t) {
  double whole = std::floor(t);
  auto nanosec = static_cast<std::int64_t>(std::llround((t - whole) * 1e9));
  if (nanosec >= 1'000'000'000) {
    nanosec -= 1'000'000'000;
    whole += 1.0;
  }
  return {static_cast<std::int32_t>(whole), static_cast<std::uint32_t>(nanosec)};
}

// The stamp's time: the run's step time it was written from, else its seconds.
double time_of(const Stamp& stamp, std::span<const double> steps) {
  const double t = static_cast<double>(stamp.sec) + static_cast<double>(stamp.nanosec) * 1e-9;
  const auto near = static_cast<std::size_t>(std::lower_bound(steps.begin(), steps.end(), t) - steps.begin());
  for (std::size_t k = near > 0 ? near - 1 : 0; k < steps.size() && k <= near + 1; ++k) {
    const Stamp step = ros_time(steps[k]);
    if (step.sec == stamp.sec && step.nanosec == stamp.nanosec) return steps[k];
  }
  return t;
}

}  // namespace

std::string uwb_tag_frame(const std::string& robot, std::size_t tag) {
  return robot + std::string(kTagFrame) + (tag == 0 ? std::string() : "_" + std::to_string(tag));
}

std::optional<std::size_t> uwb_tag_of(const std::string& frame, const std::string& robot) {
  const std::string base = robot + std::string(kTagFrame);
  if (frame.rfind(base + "_", 0) != 0) return frame == base ? std::optional<std::size_t>(0) : std::nullopt;
  const std::string_view digits = std::string_view(frame).substr(base.size() + 1);
  std::size_t tag = 0;
  const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), tag);
  if (error != std::errc() || end != digits.data() + digits.size() || digits.empty()) return std::nullopt;
  return tag;
}

namespace {

bool ends_with(const std::string& text, std::string_view suffix) {
  return text.size() > suffix.size() && text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The robot of a topic /<robot>/joint_states or /<robot>/uwb/ranges of the right type, else none.
std::optional<std::string> robot_of(const record::McapChannel& channel) {
  if (channel.topic.empty() || channel.topic[0] != '/' || channel.message_encoding != "cdr") return std::nullopt;
  for (const auto& [suffix, type] : {std::pair{kJointStates, kJointStateType}, std::pair{kUwbRanges, kUwbRangesType}}) {
    if (ends_with(channel.topic, suffix) && channel.schema_name == type) {
      return channel.topic.substr(1, channel.topic.size() - 1 - suffix.size());
    }
  }
  return std::nullopt;
}

class Decoder {
 public:
  Decoder(const std::string& path, const std::string& robot, const Scenario& scenario, std::span<const double> steps)
      : path_(path),
        wanted_(robot),
        anchors_(scenario.uwb.anchors.size()),
        tags_(scenario.uwb.body_tags().size()),
        radius_(scenario.motor.nominal.wheel_radius),
        steps_(steps) {}

  void channel(const record::McapChannel& channel) {
    const std::optional<std::string> robot = robot_of(channel);
    if (!robot) return;
    if (std::find(log_.robots.begin(), log_.robots.end(), *robot) == log_.robots.end()) log_.robots.push_back(*robot);
    if (log_.robot.empty() && (wanted_.empty() || *robot == wanted_)) log_.robot = *robot;
    if (*robot == log_.robot) kinds_[channel.id] = ends_with(channel.topic, kJointStates);
  }

  void message(const record::McapChannel& channel, const record::McapMessage& message) {
    const auto kind = kinds_.find(channel.id);
    if (kind == kinds_.end()) return;
    try {
      Cdr cdr(message.data);
      std::string frame;
      const double t = time_of(header(cdr, frame), steps_);
      double& last = kind->second ? last_odometry_ : last_range_;
      if (t < last) throw DecodeError{"its stamp " + format_value(t) + " s is before the previous one's " + format_value(last)};
      last = t;
      if (kind->second) {
        joint_state(cdr, t);
      } else {
        ranges(cdr, t, frame);
      }
    } catch (const DecodeError& error) {
      throw LogFileError(record::mcap_error_text(path_, message.offset,
                                                 channel.topic + " message " + std::to_string(message.sequence) + ": " +
                                                     error.what));
    }
  }

  RecordingLog finish() {
    if (log_.robot.empty()) {
      if (wanted_.empty()) throw LogFileError(path_ + ": no robot's " + std::string(kUwbRanges) + " or " +
                                              std::string(kJointStates) + " in the recording");
      std::string robots;
      for (const std::string& robot : log_.robots) robots += (robots.empty() ? "" : ", ") + robot;
      throw LogFileError(path_ + ": no robot " + wanted_ + " in the recording" +
                         (robots.empty() ? std::string() : " (it holds " + robots + ")"));
    }
    if (log_.ranges.empty()) throw LogFileError(path_ + ": /" + log_.robot + std::string(kUwbRanges) + " holds no ranges");
    return std::move(log_);
  }

 private:
  void joint_state(Cdr& cdr, double t) {
    const std::size_t names = cdr.length("name", 5);
    std::optional<std::size_t> left;
    std::optional<std::size_t> right;
    for (std::size_t i = 0; i < names; ++i) {
      const std::string name = cdr.string("name");
      if (name == kLeftJoint) left = i;
      if (name == kRightJoint) right = i;
    }
    static_cast<void>(cdr.doubles("position"));
    const std::vector<double> velocity = cdr.doubles("velocity");
    if (!left || !right) throw DecodeError{"no joints named left_wheel_joint and right_wheel_joint"};
    if (velocity.size() != names) {
      throw DecodeError{"velocity has " + std::to_string(velocity.size()) + " values for " + std::to_string(names) +
                        " joints"};
    }
    const double v_left = velocity[*left] * radius_;
    const double v_right = velocity[*right] * radius_;
    if (!std::isfinite(v_left) || !std::isfinite(v_right)) throw DecodeError{"a wheel speed is not finite"};
    log_.odometry.push_back({t, v_left, v_right});
  }

  void ranges(Cdr& cdr, double t, const std::string& frame) {
    const std::optional<std::size_t> tag = uwb_tag_of(frame, log_.robot);
    if (!tag || *tag >= tags_) {
      throw DecodeError{"frame_id \"" + frame + "\" is not a tag of uwb.tags (" + std::to_string(tags_) +
                        " of them: " + log_.robot + std::string(kTagFrame) + " or " + log_.robot +
                        std::string(kTagFrame) + "_<k>)"};
    }
    const std::size_t n = cdr.length("ranges", 12);
    for (std::size_t i = 0; i < n; ++i) {
      const auto anchor = cdr.get<std::uint32_t>("ranges.anchor");
      const auto range = cdr.get<double>("ranges.range");
      if (anchor >= anchors_) {
        throw DecodeError{"anchor " + std::to_string(anchor) + " is not an anchor index of uwb.anchors (" +
                          std::to_string(anchors_) + " of them)"};
      }
      if (!std::isfinite(range) || range < 0.0) throw DecodeError{"range " + format_value(range) + " m is not a distance"};
      log_.ranges.push_back({t, anchor, *tag, range});
    }
  }

  std::string path_;
  std::string wanted_;
  std::size_t anchors_;
  std::size_t tags_;
  double radius_;
  std::span<const double> steps_;
  std::map<std::uint16_t, bool> kinds_;  ///< the robot's channels: true for joint_states
  double last_odometry_{-std::numeric_limits<double>::infinity()};
  double last_range_{-std::numeric_limits<double>::infinity()};
  RecordingLog log_;
};

}  // namespace

RecordingLog read_recording_log(const std::string& path, const std::string& robot, const Scenario& scenario,
                                std::span<const double> step_times) {
  Decoder decoder(path, robot, scenario, step_times);
  record::McapVisitor visitor;
  visitor.channel = [&](const record::McapChannel& channel) { decoder.channel(channel); };
  visitor.message = [&](const record::McapChannel& channel, const record::McapMessage& message) {
    decoder.message(channel, message);
  };
  try {
    record::read_mcap(path, visitor);
  } catch (const record::McapReadError& error) {
    throw LogFileError(error.what());
  }
  return decoder.finish();
}

LocalizeOutcome localize_recording(const Scenario& scenario, const std::string& path, const std::string& robot,
                                   const std::optional<std::vector<TruthSample>>& truth) {
  const Plan plan = plan_scenario(scenario);
  const std::vector<double> steps = sample_times(run_duration(scenario, plan), scenario.sim.dt);
  const RecordingLog log = read_recording_log(path, robot, scenario, steps);
  const std::optional<std::size_t> index = plan.index_of(log.robot);
  if (!index) {
    throw LogFileError(path + ": robot " + log.robot +
                       " is not one of the scenario's robots: localize with the scenario of the recorded run");
  }
  const Pose2 start = initial_poses(plan).at(*index);
  LocalizeOutcome outcome =
      localize_log(scenario, Eigen::Vector3d(start.x, start.y, start.heading), log.ranges, log.odometry, truth);
  outcome.robot = log.robot;
  return outcome;
}

}  // namespace formation::io
