// The recording's bytes are the wire's: serialize() of every recorded type equals what a Cyclone DDS
// reader receives from a writer of the same sample (dds_takecdr), header and padding included. The
// recording's budget refuses a run before any work. And a recording holds what the robots measured: its
// replay (`formation localize --recording`) gives the run's own estimates.

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"
#include "formation/dds/recording.hpp"
#include "formation/dds/run_recording.hpp"
#include "formation/io/recording_log.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/simulator.hpp"
#include "support/scenarios.hpp"
#include "wire_bytes.hpp"

namespace formation::dds {
namespace {

/// What a reader in another participant of this process receives for `sample` on `topic`.
template <typename T>
std::vector<std::uint8_t> wire_bytes(const std::string& topic, const T& sample) {
  // Domains 230-231: above the other DDS tests' (test_dds_runtime: 1-200, test_dds_messages: 200-229) and
  // the highest that the shipped configuration (MaxAutoParticipantIndex 100) allows.
  const std::uint32_t domain = 230 + static_cast<std::uint32_t>(getpid() % 2);
  Participant writer_participant(domain);
  Participant reader_participant(domain);
  Writer<T> writer(writer_participant, topic, QosProfile::ros_default);
  Reader<T> reader(reader_participant, topic, QosProfile::ros_default);
  return test::received_bytes(writer, reader, sample, topic);
}

template <typename T>
void expect_wire_bytes(const std::string& topic, const T& sample) {
  const std::vector<unsigned char> recorded = serialize(&sample, Descriptor<T>::get());
  EXPECT_EQ(recorded, wire_bytes(topic, sample)) << topic;
  EXPECT_EQ(recorded.size() % 4, 0U) << topic;
}

TEST(Recording, EveryRecordedTypeSerializesAsOnTheWire) {
  expect_wire_bytes("rt/clock", make_clock(12.34));
  expect_wire_bytes("rt/a/cmd_vel", make_twist({0.5, -0.25}));
  JointStateBuffer joints;
  expect_wire_bytes("rt/a/joint_states", make_joint_state(1.5, {0.1, 0.2}, 0.05, joints));
  UwbRangesBuffer uwb;  // an odd-length frame name: the body needs padding
  const std::vector<RangeMeasurement> ranges{{0, 3.5}, {2, 4.25}};
  expect_wire_bytes("rt/abc/uwb/ranges", make_uwb_ranges(0.1, "abc", ranges, uwb));
  OdometryBuffer odom;
  expect_wire_bytes("rt/a/odom", make_odometry(2.0, "a", {1.0, 2.0, 0.3}, Eigen::Matrix3d::Identity(), {0.5, 0.1},
                                               {0.01, 0.02}, odom));
  NodeStatus status;
  status.code = to_status_code(AgentStatus::tracking);
  expect_wire_bytes("rt/a/status", make_status(3.0, status));
  FrameBroadcast state;
  state.t = 0.2;
  expect_wire_bytes("rt/a/leader_state", make_frame_broadcast(state));
  PoseStampedMsg pose{};
  pose.header.frame_id = const_cast<char*>("map");
  pose.pose.orientation.w = 1.0;
  expect_wire_bytes("rt/a/reference_pose", pose);
  std::vector<PoseStampedMsg> poses(3, pose);
  PathMsg path{};
  path.header.frame_id = const_cast<char*>("map");
  path.poses._length = path.poses._maximum = 3;
  path.poses._buffer = poses.data();
  expect_wire_bytes("rt/a/reference", path);
}

TEST(Recording, TheBudgetRefusesALongRunBeforeAnyWork) {
  Scenario scenario;
  const Plan plan = plan_scenario(scenario);
  const RecordEstimate small = Recorder::estimate(scenario, plan);
  EXPECT_LT(small.messages, kMaxRecordMessages);
  scenario.sim.dt = 0.001;
  scenario.sim.duration = 2000.0;
  const RecordEstimate large = Recorder::estimate(scenario, plan);
  // Three robots: the clock and six topics each every step (leader_state too, by default), one more each on
  // a ranging step (10 Hz).
  EXPECT_EQ(large.messages, 2'000'001U * 19U + 20'001U * 3U + 3U);
  try {
    Recorder::require_within_budget(scenario, plan);
    FAIL() << "no exception";
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), "--record");
    EXPECT_NE(std::string(error.what()).find("more than the limit of 20000000"), std::string::npos) << error.what();
  }
}

// Every robot's estimate at every step of a run.
class Estimates final : public RunObserver {
 public:
  void on_fix(std::size_t, const FixSample&) override {}
  void on_step(std::size_t, double t, const std::vector<RobotSample>& robots) override {
    estimates_.resize(robots.size());
    for (std::size_t i = 0; i < robots.size(); ++i) estimates_[i][t] = robots[i].estimate;
  }
  std::vector<std::map<double, Pose2>> estimates_;
};

// Records a run of `s`, replays robot `robot`'s measurements from the file and compares with the run's
// estimates of that robot: to the bit when `tolerance` is 0. Returns the largest position difference.
double replay_recording(const Scenario& s, std::size_t robot, double tolerance) {
  const Plan plan = plan_scenario(s);
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("formation_replay_" + std::to_string(getpid()) + ".mcap");
  Estimates run;
  {
    RunRecording recording(path, s, plan);
    ObserverList observers({&recording, &run});
    simulate(s, plan, observers);
    recording.close();
    EXPECT_EQ(recording.failed(), 0U);
  }
  const io::LocalizeOutcome replay = io::localize_recording(s, path.string(), plan.robots.at(robot).name, std::nullopt);
  std::filesystem::remove(path);
  EXPECT_EQ(replay.robot, plan.robots.at(robot).name);
  const std::map<double, Pose2>& estimates = run.estimates_.at(robot);
  EXPECT_GT(replay.replay.estimates.size(), estimates.size() / 2);
  double largest = 0.0;
  for (const EstimateRow& row : replay.replay.estimates) {
    const auto found = estimates.find(row.t);
    if (found == estimates.end()) {
      ADD_FAILURE() << "t = " << row.t << " is no step of the run";
      break;
    }
    const Pose2& estimate = found->second;
    largest = std::max(largest, std::hypot(row.x - estimate.x, row.y - estimate.y));
    if (tolerance == 0.0) {
      EXPECT_EQ(row.x, estimate.x) << "t = " << row.t;
      EXPECT_EQ(row.y, estimate.y) << "t = " << row.t;
      EXPECT_EQ(row.heading, estimate.heading) << "t = " << row.t;
      if (row.x != estimate.x || row.y != estimate.y || row.heading != estimate.heading) break;
    }
  }
  EXPECT_LE(largest, tolerance);
  return largest;
}

Scenario replayed_run() {
  Scenario s;
  s.leader.goal = {30.0, 8.0, deg_to_rad(30.0)};
  s.sim.odometry_noise = 0.02;
  s.uwb.outlier_probability = 0.05;
  // JointState carries rad/s: (v / r) · r is v to the bit for a wheel radius that is a power of two.
  s.motor.nominal.wheel_radius = 0.125;
  return s;
}

TEST(Recording, ItsReplayGivesTheRunsEstimatesToTheBit) {
  const Scenario s = replayed_run();
  static_cast<void>(replay_recording(s, 0, 0.0));
  static_cast<void>(replay_recording(s, 2, 0.0));  // a follower, from its own start
}

TEST(Recording, ItsReplayGivesTheRunsEstimatesToTheBitRangeByRangeWithTags) {
  Scenario s = test_support::with_real_ranging(replayed_run());
  s.uwb.loss_probability = 0.1;
  static_cast<void>(replay_recording(s, 0, 0.0));
}

TEST(Recording, ItsReplayAtAnyWheelRadiusDiffersByRoundingOnly) {
  Scenario s = replayed_run();
  s.motor.nominal.wheel_radius = 0.1;
  // The wheel speeds' one rounding each way through rad/s: 2e-15 m at most here.
  const double largest = replay_recording(s, 0, 1e-12);
  std::ostringstream text;
  text << largest;
  RecordProperty("largest_difference_m", text.str());
}

}  // namespace
}  // namespace formation::dds
