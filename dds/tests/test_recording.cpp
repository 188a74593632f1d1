// The recording's bytes are the wire's: serialize() of every recorded type equals what a Cyclone DDS
// reader receives from a writer of the same sample (dds_takecdr), header and padding included. And the
// recording's budget refuses a run before any work.

#include <gtest/gtest.h>

#include <dds/ddsi/ddsi_serdata.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "formation/core/validation.hpp"
#include "formation/dds/recording.hpp"
#include "formation/planning/plan.hpp"

namespace formation::dds {
namespace {

/// What a reader in another participant of this process receives for `sample` on `topic`.
template <typename T>
std::vector<unsigned char> wire_bytes(const std::string& topic, const T& sample) {
  // Domains 230-231: above the other DDS tests' (test_dds_runtime: 1-200, test_dds_messages: 200-229) and
  // the highest that the shipped configuration (MaxAutoParticipantIndex 100) allows.
  const std::uint32_t domain = 230 + static_cast<std::uint32_t>(getpid() % 2);
  Participant writer_participant(domain);
  Participant reader_participant(domain);
  Writer<T> writer(writer_participant, topic, QosProfile::ros_default);
  Reader<T> reader(reader_participant, topic, QosProfile::ros_default);
  for (int i = 0; i < 500 && (writer.matched() == 0 || reader.matched() == 0); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(writer.write(sample));
  for (int i = 0; i < 500; ++i) {
    ddsi_serdata* data = nullptr;
    dds_sample_info_t info;
    if (dds_takecdr(reader.get(), &data, 1, &info, DDS_ANY_STATE) == 1) {
      std::vector<unsigned char> bytes(ddsi_serdata_size(data));
      ddsi_serdata_to_ser(data, 0, bytes.size(), bytes.data());
      ddsi_serdata_unref(data);
      return bytes;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ADD_FAILURE() << "no sample received on " << topic;
  return {};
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
  // Three robots: the clock and five topics each every step, two more each on a ranging step (10 Hz).
  EXPECT_EQ(large.messages, 2'000'001U * 16U + 20'001U * 6U + 3U);
  try {
    Recorder::require_within_budget(scenario, plan);
    FAIL() << "no exception";
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), "--record");
    EXPECT_NE(std::string(error.what()).find("more than the limit of 20000000"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace formation::dds
