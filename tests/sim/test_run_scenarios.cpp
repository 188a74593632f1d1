// Scenario files for a run (the uwb, motor, pid, control, ekf and faults sections): every rule that
// validate() enforces is reachable from a file, and its error names the file, the line and the key.

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "formation/io/scenario_file.hpp"
#include "formation/sim/scenario.hpp"
#include "support/expect_scenario_error.hpp"

namespace formation {
namespace {

constexpr const char* kSource = "run.yaml";

struct BadFile {
  std::string name;     ///< test name
  std::string yaml;     ///< the file
  int line;             ///< where the error must point (1-based)
  std::string key;      ///< the dotted key it must name
  std::string message;  ///< a fragment of what it must say
};

void PrintTo(const BadFile& bad, std::ostream* out) { *out << bad.name; }

class RefusedRunScenario : public ::testing::TestWithParam<BadFile> {};

TEST_P(RefusedRunScenario, NamesTheFileTheLineAndTheKey) {
  const BadFile& bad = GetParam();
  test_support::expect_scenario_error(bad.yaml, kSource, bad.line, bad.key, {bad.message});
}

// Each file sets one bad value (or a bad combination); the line is that of the offending key.
const std::vector<BadFile> kBadFiles = {
    // uwb: the anchors must fix a position, refused before anything runs.
    {"TwoAnchors", "sim:\n  seed: 3\nuwb:\n  anchors: [[0, 0, 3], [50, 0, 3]]\n", 4, "uwb.anchors",
     "2 anchors given, at least 3 are needed"},
    {"NoAnchors", "uwb:\n  anchors: []\n", 2, "uwb.anchors", "0 anchors given"},
    {"CollinearAnchors", "uwb:\n  anchors:\n    - [0, 0, 3]\n    - [50, 10, 3]\n    - [100, 20, 2]\n    - [25, 5, 1]\n",
     2, "uwb.anchors", "lie on one line"},
    {"NonFiniteAnchor", "uwb:\n  anchors: [[0, 0, 3], [50, 0, .nan], [0, 50, 3]]\n", 2, "uwb.anchors[1]",
     "is not a finite point"},
    {"AnchorWithTwoCoordinates", "uwb:\n  anchors: [[0, 0, 3], [50, 0], [0, 50, 3]]\n", 2, "uwb.anchors[1]",
     "expected [x, y, z]"},
    {"LossProbabilityOne", "uwb:\n  loss_probability: 1\n", 2, "uwb.loss_probability", "must be within [0, 1)"},
    {"NegativeOutlierProbability", "uwb:\n  outlier_probability: -0.1\n", 2, "uwb.outlier_probability",
     "must be within [0, 1)"},
    {"UnknownUwbKey", "uwb:\n  range_noise_sd: 0.1\n", 2, "uwb.range_noise_sd",
     "did you mean \"uwb.range_noise_std\"?"},

    // motor, pid, control and ekf: each numeric key's range is checked for every key of the table
    // (ScenarioFile.EveryNumericKeyRefusesWhatItsDeclaredRangeRefuses); what is left is not a range.
    {"NonNumericMismatch", "motor:\n  right_mismatch:\n    resistance: big\n", 3, "motor.right_mismatch.resistance",
     "expected a number, got \"big\""},
    {"SetpointWeightAboveOne", "pid:\n  setpoint_weight: 1.5\n", 2, "pid.setpoint_weight", "must be within [0, 1]"},
    {"UnknownMode", "control:\n  mode: closed\n", 2, "control.mode", "\"closed\" is not one of closed_loop, open_loop"},
    {"UnknownWheelMode", "control:\n  wheels: feedforward\n", 2, "control.wheels",
     "\"feedforward\" is not one of pid, feedforward_only"},
    {"UnknownLaw", "control:\n  law: stanley\n", 2, "control.law",
     "\"stanley\" is not one of kanayama, pure_pursuit, regulated_pure_pursuit"},
    {"RotateToHeadingNotAFlag", "control:\n  pursuit:\n    use_rotate_to_heading: yes\n", 3,
     "control.pursuit.use_rotate_to_heading", "\"yes\" is not one of false, true"},
    {"LookaheadLimitsOutOfOrder", "control:\n  pursuit:\n    min_lookahead_dist: 2.0\n    max_lookahead_dist: 1.0\n", 4,
     "control.pursuit.max_lookahead_dist", "1 m must be at least min_lookahead_dist (2 m)"},

    // faults: pushes.
    {"PushOfAnUnknownRobot", "faults:\n  pushes:\n    - {robot: middle, time: 60, dx: 0, dy: 1}\n", 3,
     "faults.pushes[0].robot", "\"middle\" is not a robot of this formation"},
    {"SecondPushOfAnUnknownRobot",
     "faults:\n  pushes:\n    - {robot: left, time: 60, dy: 1}\n    - robot: rear\n      time: 70\n", 4,
     "faults.pushes[1].robot", "\"rear\" is not a robot of this formation"},
    {"PushOfARobotOfAnotherShape", "formation:\n  shape: column\nfaults:\n  pushes: [{robot: left, time: 10}]\n", 4,
     "faults.pushes[0].robot", "\"left\" is not a robot of this formation"},
    {"PushWithoutRobot", "faults:\n  pushes:\n    - {time: 60, dy: 1}\n", 3, "faults.pushes[0].robot",
     "every push names a robot"},
    {"PushAtNegativeTime", "faults:\n  pushes:\n    - {robot: left, time: -1, dy: 1}\n", 3, "faults.pushes[0].time",
     "must be at least 0"},
    {"PushByNaN", "faults:\n  pushes:\n    - {robot: left, time: 5, dx: .nan}\n", 3, "faults.pushes[0].dx",
     "is not a finite number"},
    {"PushWithUnknownKey", "faults:\n  pushes:\n    - {robot: left, tme: 5}\n", 3, "faults.pushes[0].tme",
     "did you mean \"faults.pushes[0].time\"?"},
    {"PushesNotAList", "faults:\n  pushes: {robot: left}\n", 2, "faults.pushes", "expected a list"},

    // faults: silences.
    {"SilenceOfAnUnknownRobot", "faults:\n  silences:\n    - {robot: middle, time: 60}\n", 3,
     "faults.silences[0].robot", "\"middle\" is not a robot of this formation"},
    {"SilenceWithoutRobot", "faults:\n  silences:\n    - {time: 60}\n", 3, "faults.silences[0].robot",
     "every silence names a robot"},
    {"SilenceAtNegativeTime", "faults:\n  silences:\n    - {robot: leader, time: -1}\n", 3,
     "faults.silences[0].time", "must be at least 0"},
    {"SilenceWithUnknownKey", "faults:\n  silences:\n    - {robot: left, at: 5}\n", 3, "faults.silences[0].at",
     "faults.silences[0]"},
    {"SilencesNotAList", "faults:\n  silences: {robot: left}\n", 2, "faults.silences", "expected a list"},

    // faults: anchor failures.
    {"AnchorFailureIndexBeyondTheAnchors", "faults:\n  anchor_failures:\n    - {anchor: 4, time: 10}\n", 3,
     "faults.anchor_failures[0].anchor", "4 is not an anchor index (uwb.anchors has 4)"},
    {"AnchorFailureIndexBeyondThreeAnchors",
     "uwb:\n  anchors: [[0, 0, 3], [50, 0, 3], [0, 50, 3]]\nfaults:\n  anchor_failures:\n    - {anchor: 0, time: 5}\n"
     "    - {anchor: 3, time: 10}\n",
     6, "faults.anchor_failures[1].anchor", "3 is not an anchor index (uwb.anchors has 3)"},
    {"NegativeAnchorIndex", "faults:\n  anchor_failures:\n    - {anchor: -1, time: 10}\n", 3,
     "faults.anchor_failures[0].anchor", "-1 must be at least 0"},
    {"FractionalAnchorIndex", "faults:\n  anchor_failures:\n    - {anchor: 1.5, time: 10}\n", 3,
     "faults.anchor_failures[0].anchor", "expected an integer, got \"1.5\""},
    {"AnchorFailureWithoutIndex", "faults:\n  anchor_failures:\n    - {time: 10}\n", 3,
     "faults.anchor_failures[0].anchor", "every anchor failure names an anchor index"},
    {"AnchorFailureAtNegativeTime", "faults:\n  anchor_failures:\n    - {anchor: 0, time: -10}\n", 3,
     "faults.anchor_failures[0].time", "must be at least 0"},

    // faults: outlier bursts and the recovery criterion.
    {"OutlierBurstEndingBeforeItStarts", "faults:\n  outliers:\n    - {start: 30, end: 20, probability: 0.3}\n", 3,
     "faults.outliers[0].start", "must be less than faults.outliers[0].end"},
    {"OutlierProbabilityAboveOne", "faults:\n  outliers:\n    - {start: 10, end: 20, probability: 1.5}\n", 3,
     "faults.outliers[0].probability", "must be within [0, 1]"},
    {"OutlierBurstAtNegativeTime", "faults:\n  outliers:\n    - {start: -1, end: 20, probability: 0.5}\n", 3,
     "faults.outliers[0].start", "must be at least 0"},
    {"UnknownFaultKind", "faults:\n  anchor_failure: []\n", 2, "faults.anchor_failure",
     "did you mean \"faults.anchor_failures\"?"},
};

INSTANTIATE_TEST_SUITE_P(EveryRule, RefusedRunScenario, ::testing::ValuesIn(kBadFiles),
                         [](const ::testing::TestParamInfo<BadFile>& info) { return info.param.name; });

TEST(RunScenario, EveryRunSectionIsReadIntoTheScenario) {
  const Scenario s = io::parse_scenario(R"(
sim: {seed: 42, duration: 90}
uwb:
  anchors: [[0, 0, 3], [80, 0, 3], [80, 60, 2], [0, 60, 2]]
  range_noise_std: 0.05
  rate: 5
motor:
  left_mismatch: {resistance: 1, torque_constant: 1}
  body_mass: 15
pid: {kp: 40, ki: 100, setpoint_weight: 1}
control:
  mode: open_loop
  wheels: feedforward_only
  k_x: 1
  odometry_noise: 0
  leader_timeout: 0.3
  max_decel: 0.8
ekf: {gate: 20}
faults:
  pushes: [{robot: right, time: 60, dx: 0.5, dy: -1}, {robot: leader, time: 70}]
  anchor_failures: [{anchor: 3, time: 20}]
  outliers: [{start: 30, end: 40, probability: 0.2}]
  recovery_tolerance: 0.1
  recovery_hold: 2
)",
                                        kSource);
  EXPECT_EQ(s.sim.seed, 42u);
  ASSERT_EQ(s.uwb.anchors.size(), 4u);
  EXPECT_EQ(s.uwb.anchors[2], Eigen::Vector3d(80, 60, 2));
  EXPECT_EQ(s.uwb.range_noise_std, 0.05);
  EXPECT_EQ(s.uwb.rate, 5.0);
  EXPECT_EQ(s.motor.left_mismatch.resistance, 1.0);
  EXPECT_EQ(s.motor.left_mismatch.torque_constant, 1.0);
  EXPECT_EQ(s.motor.left_mismatch.viscous_friction, kLeftMotorMismatch.viscous_friction);  // unset keeps its default
  EXPECT_EQ(s.motor.body_mass, 15.0);
  EXPECT_EQ(s.pid.kp, 40.0);
  EXPECT_EQ(s.pid.setpoint_weight, 1.0);
  EXPECT_EQ(s.control.mode, ControlMode::open_loop);
  EXPECT_EQ(s.wheels, WheelControlMode::feedforward_only);
  EXPECT_EQ(s.control.gains.k_x, 1.0);
  EXPECT_EQ(s.sim.odometry_noise, 0.0);
  EXPECT_EQ(s.control.parent_timeout, 0.3);
  EXPECT_EQ(s.control.max_decel, 0.8);
  EXPECT_EQ(s.ekf.gate, 20.0);
  ASSERT_EQ(s.faults.pushes.size(), 2u);
  EXPECT_EQ(s.faults.pushes[0].robot, "right");
  EXPECT_EQ(s.faults.pushes[0].time, 60.0);
  EXPECT_EQ(s.faults.pushes[0].displacement, Eigen::Vector2d(0.5, -1.0));
  EXPECT_EQ(s.faults.pushes[1].robot, "leader");
  EXPECT_EQ(s.faults.pushes[1].displacement, Eigen::Vector2d::Zero());
  ASSERT_EQ(s.faults.anchor_failures.size(), 1u);
  EXPECT_EQ(s.faults.anchor_failures[0].anchor, 3u);
  EXPECT_EQ(s.faults.anchor_failures[0].time, 20.0);
  ASSERT_EQ(s.faults.outliers.size(), 1u);
  EXPECT_EQ(s.faults.outliers[0].probability, 0.2);
  EXPECT_EQ(s.faults.recovery_tolerance, 0.1);
  EXPECT_EQ(s.faults.recovery_hold, 2.0);
}

TEST(RunScenario, APushMayNameAnyRobotOfACustomFormation) {
  const Scenario s = io::parse_scenario(
      "formation:\n  followers: [{name: scout, x: -5, y: 0}, {name: tail, x: -5, y: 0, leader: scout}]\n"
      "faults:\n  pushes: [{robot: tail, time: 5, dx: 1}]\n",
      kSource);
  EXPECT_EQ(s.faults.pushes[0].robot, "tail");
}

TEST(RunScenario, TheDefaultFileParsesBackToTheDefaultRunSections) {
  const Scenario s = io::parse_scenario(io::default_scenario_yaml(), "default.yaml");
  const Scenario d;
  EXPECT_EQ(s.uwb.anchors, d.uwb.anchors);
  EXPECT_EQ(s.uwb.range_noise_std, d.uwb.range_noise_std);
  EXPECT_EQ(s.motor.left_mismatch.resistance, d.motor.left_mismatch.resistance);
  EXPECT_EQ(s.motor.right_mismatch.viscous_friction, d.motor.right_mismatch.viscous_friction);
  EXPECT_EQ(s.pid.kp, d.pid.kp);
  EXPECT_EQ(s.control.mode, d.control.mode);
  EXPECT_EQ(s.control.gains.k_theta, d.control.gains.k_theta);
  EXPECT_EQ(s.ekf.initial_heading_std, d.ekf.initial_heading_std);
  EXPECT_TRUE(s.faults.pushes.empty());
  EXPECT_EQ(s.faults.recovery_tolerance, d.faults.recovery_tolerance);
}

}  // namespace
}  // namespace formation
