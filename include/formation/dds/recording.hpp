#pragma once
// `--record FILE.mcap`: a run as rosbag2 records it with `ros2 bag record -s mcap` (docs/dds.md,
// "Recording"): every topic of the distributed runtime under its ROS 2 name (/clock, /<robot>/cmd_vel,
// …) with message encoding "cdr" (each sample's XCDR1 bytes as Cyclone DDS puts them on the wire,
// CDR_LE header first), "ros2msg" schemas with the full message definitions, rosbag2's channel metadata
// (offered_qos_profiles, topic_type_hash), and log and publish time = the message's simulation time.
// Plus each robot's plan: /<robot>/reference (nav_msgs/Path, once at t = 0) and /<robot>/reference_pose
// (geometry_msgs/PoseStamped, every step). `formation launch` records in the world process, `formation
// run` through a RunObserver; both use the conversions of messages.hpp.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "formation/dds/messages.hpp"
#include "formation/planning/plan.hpp"
#include "formation/record/mcap_writer.hpp"
#include "formation/sim/run_observer.hpp"
#include "formation/sim/scenario.hpp"

namespace formation::dds {

using PoseStampedMsg = geometry_msgs_msg_dds__PoseStamped_;
using PathMsg = nav_msgs_msg_dds__Path_;

template <>
struct Descriptor<PoseStampedMsg> {
  static const dds_topic_descriptor_t* get() noexcept { return &geometry_msgs_msg_dds__PoseStamped__desc; }
};
template <>
struct Descriptor<PathMsg> {
  static const dds_topic_descriptor_t* get() noexcept { return &nav_msgs_msg_dds__Path__desc; }
};

/// A recording's budget: it is refused before the run when its estimate (messages × their sizes) is over.
inline constexpr std::uint64_t kMaxRecordMessages = 20'000'000;
inline constexpr std::uint64_t kMaxRecordBytes = std::uint64_t{4} << 30U;  ///< uncompressed message bytes
/// /<robot>/reference holds the plan's reference at every step, decimated to at most this many poses.
inline constexpr std::size_t kMaxReferencePoses = 2000;

/// What a recording of a scenario holds, before it is made.
struct RecordEstimate {
  std::uint64_t messages{0};
  std::uint64_t bytes{0};
};

/// Every recorded topic of one robot; the clock is apart.
enum class RecordedTopic {
  joint_states,
  uwb_ranges,
  frame_broadcast,
  cmd_vel,
  odom,
  status,
  reference,
  reference_pose
};

/// Writes one recording. Channels are made for every topic at construction, and the references'
/// paths are written then; the run then hands each message with the time it is for.
class Recorder {
 public:
  /// Throws ParameterError("--record", …) when the estimate is over the budget, and when the file cannot
  /// be created; both before any work.
  Recorder(const std::filesystem::path& path, const Scenario& scenario, const Plan& plan);

  /// The estimate for a scenario: the messages of every step (the clock, five topics per robot, two
  /// more on ranging steps) and the references, their sizes measured on samples.
  [[nodiscard]] static RecordEstimate estimate(const Scenario& scenario, const Plan& plan);
  /// The estimate of a run of `robots` robots that ends at `run_end` (run_duration).
  [[nodiscard]] static RecordEstimate estimate(const Scenario& scenario, std::size_t robots, double run_end);
  /// Throws ParameterError("--record", …) naming the estimate and the limit when it is over the budget.
  static void require_within_budget(const Scenario& scenario, const Plan& plan);
  /// The same before planning, from the scenario alone (run_duration_before_planning, which time scaling
  /// only lengthens: the planned run is checked again).
  static void require_within_budget(const Scenario& scenario);

  /// One message of robot `robot` on `topic`, for simulation time `t`. False (and counted in failed())
  /// when it could not be written; never throws.
  template <typename T>
  bool write(std::size_t robot, RecordedTopic topic, double t, const T& sample) noexcept {
    return write(robot, topic, to_ros_time(t), sample);
  }
  /// The same at a ROS time (a received message's stamp, exactly).
  template <typename T>
  bool write(std::size_t robot, RecordedTopic topic, const TimeMsg& stamp, const T& sample) noexcept {
    const std::size_t index = robot * kTopics + static_cast<std::size_t>(topic);
    if (index >= channels_.size()) {
      ++failed_;
      return false;
    }
    return put(channels_[index], stamp, &sample, Descriptor<T>::get());
  }
  bool write_clock(double t) noexcept;
  /// /<robot>/reference_pose of every robot at time t: the plan's references.
  bool write_references(double t, const std::vector<ReferenceState>& references) noexcept;

  /// Writes the summary and closes the file. Throws record::McapError on an I/O error.
  void close();
  [[nodiscard]] std::uint64_t messages() const noexcept { return writer_->message_count(); }
  /// Messages that could not be written.
  [[nodiscard]] std::uint64_t failed() const noexcept { return failed_; }
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }

 private:
  static constexpr std::size_t kTopics = 8;
  bool put(std::uint16_t channel, const TimeMsg& stamp, const void* sample,
           const dds_topic_descriptor_t* descriptor) noexcept;
  void write_paths(const Scenario& scenario, const Plan& plan);

  std::filesystem::path path_;
  std::optional<record::McapWriter> writer_;  ///< opened once the budget is checked
  std::uint16_t clock_{0};
  std::vector<std::uint16_t> channels_;  ///< robot × kTopics
  std::uint64_t failed_{0};
};

/// The XCDR1 bytes of a sample as Cyclone DDS puts them on the wire: the CDR_LE encapsulation header
/// (its options giving the padding count), the little-endian body, padded to a multiple of 4.
[[nodiscard]] std::vector<unsigned char> serialize(const void* sample, const dds_topic_descriptor_t* descriptor);

/// `formation run --record`: the messages the distributed runtime would publish, from the single
/// process's steps. The encoders and the ranges are what each robot measured (on_measurements: the
/// encoders' noisy wheel speeds, the ranges with their noise, bias, outliers and losses, one UwbRanges
/// per tag); what the simulator does not hand to observers is documented in docs/dds.md: the odometry
/// carries no covariance, the leader state is the plan's reference at the estimate.
class RunRecorder final : public RunObserver {
 public:
  RunRecorder(Recorder& recorder, const Scenario& scenario, const Plan& plan);
  void on_fix(std::size_t robot, const FixSample& fix) override;
  void on_measurements(std::size_t robot, double t, const std::optional<WheelSpeeds>& odometry,
                       std::span<const RangeMeasurement> ranges) override;
  void on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) override;

 private:
  Recorder& recorder_;
  const Scenario& scenario_;
  std::size_t period_;
  std::size_t broadcast_period_;  ///< steps between the robots' leader_state messages (broadcast_period)
  std::vector<std::string> names_;
  std::vector<JointStateBuffer> joints_;
  std::vector<UwbRangesBuffer> uwb_;
  std::vector<OdometryBuffer> odom_;
  std::size_t tags_;
  std::vector<std::optional<WheelSpeeds>> encoders_;     ///< each robot's, at this step (none at the first)
  std::vector<std::vector<RangeMeasurement>> ranges_;  ///< and its ranges
  std::vector<RangeMeasurement> tag_ranges_;           ///< one tag's of them
};

}  // namespace formation::dds
