#pragma once
// `formation localize --recording FILE.mcap` and formation.localize(recording=...): what one robot measured,
// read from a recording of `formation run --record` or `formation launch --record` (docs/dds.md,
// "Recording"): its UWB ranges (/<robot>/uwb/ranges, formation_msgs/msg/UwbRanges) and its encoders' wheel
// speeds (/<robot>/joint_states, sensor_msgs/msg/JointState in rad/s), decoded from their CDR bytes here.
// A recording holds no truth: compare with a truth file.

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "formation/io/localize_files.hpp"
#include "formation/localization/replay.hpp"
#include "formation/sim/scenario.hpp"

namespace formation::io {

/// One robot's measurements in a recording.
struct RecordingLog {
  std::string robot;                ///< whose they are
  std::vector<std::string> robots;  ///< every robot whose measurements the file holds, in its channels' order
  std::vector<TimedRange> ranges;
  std::vector<OdometrySample> odometry;  ///< every JointState: the first only starts the clock
};

/// The frame_id of robot `robot`'s UWB tag `tag` (an index into UwbParams::body_tags()) in its UwbRanges:
/// `<robot>/uwb_tag` for tag 0 (the only one without uwb.tags), `<robot>/uwb_tag_<k>` for tag k.
[[nodiscard]] std::string uwb_tag_frame(const std::string& robot, std::size_t tag);
/// The tag a frame_id names (the inverse of uwb_tag_frame); none for a frame that is not one of `robot`'s tags.
[[nodiscard]] std::optional<std::size_t> uwb_tag_of(const std::string& frame, const std::string& robot);

/// Reads the measurements of `robot` (empty: the first robot of the file). Ranges: anchor indices into
/// uwb.anchors, the tag from the header's frame_id (`<robot>/uwb_tag` tag 0, `<robot>/uwb_tag_<k>` tag k).
/// Wheel speeds: the joints left_wheel_joint and right_wheel_joint, velocity × motor.wheel_radius, as the
/// DDS robots read them. Times: the header stamps; a stamp that is the ROS time of one of `step_times` is
/// read as that time, so that a run's recording is replayed on the run's own clock. Throws LogFileError:
/// `file: offset N: what` for a file that is not valid MCAP or a message that cannot be decoded, and
/// `file: what` for a robot that is not in it or measurements that cannot be replayed.
[[nodiscard]] RecordingLog read_recording_log(const std::string& path, const std::string& robot,
                                              const Scenario& scenario, std::span<const double> step_times);

/// The replay of a recording of a run of `scenario`: plans the scenario for the robot's start (its plan
/// reference at t = 0, as the run started it) and the run's step times, reads the robot's measurements
/// and replays them as localize_log does (LocalizeOutcome::robot names the robot). Throws LogFileError, and ParameterError for the scenario.
[[nodiscard]] LocalizeOutcome localize_recording(const Scenario& scenario, const std::string& path,
                                                 const std::string& robot,
                                                 const std::optional<std::vector<TruthSample>>& truth);

}  // namespace formation::io
