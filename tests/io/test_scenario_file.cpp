// Scenario files: every key parses into its field, the default file reads back to the defaults, and
// every refusal names the file, the line and the key.

#include "formation/io/scenario_file.hpp"

#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/sim/scenario.hpp"
#include "support/expect_scenario_error.hpp"

namespace formation::io {
namespace {

constexpr const char* kSource = "test.yaml";

// Every planner field compared exactly (the YAML → double conversion must be lossless); the rest of
// the scenario through its JSON.
void expect_same_scenario(const Scenario& a, const Scenario& b) {
  EXPECT_EQ(a.leader.start.x, b.leader.start.x);
  EXPECT_EQ(a.leader.start.y, b.leader.start.y);
  EXPECT_EQ(a.leader.start.heading, b.leader.start.heading);
  EXPECT_EQ(a.leader.goal.x, b.leader.goal.x);
  EXPECT_EQ(a.leader.goal.y, b.leader.goal.y);
  EXPECT_EQ(a.leader.goal.heading, b.leader.goal.heading);
  EXPECT_EQ(a.leader.path, b.leader.path);
  EXPECT_EQ(a.leader.max_speed, b.leader.max_speed);
  EXPECT_EQ(a.leader.max_accel, b.leader.max_accel);
  EXPECT_EQ(a.leader.waypoints.size(), b.leader.waypoints.size());
  EXPECT_EQ(a.leader.time_scaling, b.leader.time_scaling);
  EXPECT_EQ(a.robot.wheel_base, b.robot.wheel_base);
  EXPECT_EQ(a.robot.max_wheel_speed, b.robot.max_wheel_speed);
  EXPECT_EQ(a.robot.max_wheel_accel, b.robot.max_wheel_accel);
  EXPECT_EQ(a.robot.min_separation, b.robot.min_separation);
  EXPECT_EQ(a.formation.shape, b.formation.shape);
  EXPECT_EQ(a.formation.side, b.formation.side);
  EXPECT_EQ(a.formation.spacing, b.formation.spacing);
  EXPECT_EQ(a.formation.count, b.formation.count);
  EXPECT_EQ(a.formation.columns, b.formation.columns);
  EXPECT_EQ(a.formation.followers.size(), b.formation.followers.size());
  EXPECT_EQ(a.sim.dt, b.sim.dt);
  EXPECT_EQ(a.sim.duration, b.sim.duration);
  EXPECT_EQ(a.sim.settle_time, b.sim.settle_time);
  EXPECT_EQ(a.sim.seed, b.sim.seed);
  EXPECT_EQ(a.uwb.anchors, b.uwb.anchors);
  EXPECT_EQ(a.ekf.initial_heading_std, b.ekf.initial_heading_std);
  EXPECT_EQ(scenario_to_json(a), scenario_to_json(b));
}

// A YAML document that sets the dotted `key` to `value`, one mapping level per dot.
std::string nested(const std::string& key, const std::string& value) {
  std::string out;
  std::size_t depth = 0;
  std::size_t begin = 0;
  for (std::size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', begin)) {
    out += std::string(2 * depth, ' ') + key.substr(begin, dot - begin) + ":\n";
    ++depth;
    begin = dot + 1;
  }
  return out + std::string(2 * depth, ' ') + key.substr(begin) + ": " + value + "\n";
}

struct Refusal {
  bool refused{false};
  std::string what;
  int line{-1};
  std::string key;
};

Refusal refuse(const std::string& text, const std::string& source = kSource) {
  try {
    static_cast<void>(parse_scenario(text, source));
  } catch (const ScenarioError& error) {
    return {true, error.what(), error.line(), error.key()};
  }
  return {};
}

void expect_refusal(const std::string& text, int line, const std::string& key, const std::string& also = "") {
  test_support::expect_scenario_error(text, kSource, line, key, also.empty() ? std::vector<std::string>{} : std::vector{also});
}

TEST(ScenarioFile, EmptyFileIsTheDefaultScenario) {
  expect_same_scenario(parse_scenario("", kSource), Scenario{});
  expect_same_scenario(parse_scenario("# only a comment\n", kSource), Scenario{});
}

TEST(ScenarioFile, DefaultFileParsesBackToExactlyTheDefaults) {
  const std::string text = default_scenario_yaml();
  expect_same_scenario(parse_scenario(text, "default.yaml"), Scenario{});
  // Every documented key is in the default file, at its place in the tree.
  const YAML::Node root = YAML::Load(text);
  for (const KeyDoc& doc : scenario_keys()) {
    std::vector<YAML::Node> chain{root};
    std::size_t begin = 0;
    for (std::size_t dot = doc.key.find('.'); begin != std::string::npos; dot = doc.key.find('.', begin)) {
      const std::string part = doc.key.substr(begin, dot == std::string::npos ? std::string::npos : dot - begin);
      const YAML::Node& parent = chain.back();
      chain.push_back(parent.IsMap() ? parent[part] : YAML::Node(YAML::NodeType::Undefined));
      begin = dot == std::string::npos ? std::string::npos : dot + 1;
    }
    EXPECT_TRUE(chain.back().IsDefined()) << doc.key;
  }
}

TEST(ScenarioFile, EveryKeyParsesAtItsDefault) {
  const std::vector<KeyDoc> keys = scenario_keys();
  ASSERT_GT(keys.size(), 20U);
  for (const KeyDoc& doc : keys) {
    const std::string text = nested(doc.key, doc.default_value);
    try {
      expect_same_scenario(parse_scenario(text, kSource), Scenario{});
    } catch (const std::exception& error) {
      ADD_FAILURE() << doc.key << " = " << doc.default_value << ": " << error.what();
    }
  }
}

TEST(ScenarioFile, EveryPlannerKeyLandsInItsField) {
  const std::string text = R"(leader:
  start: {x: 1.5, y: -2.5, heading_deg: 10}
  goal:
    x: 80
    y: 20
    heading_deg: 45
  path: cubic
  max_speed: 1.25
  max_accel: 0.5
  time_scaling: auto
robot:
  wheel_base: 0.4
  max_wheel_speed: 3
  max_wheel_accel: 2
  min_separation: 0.5
formation:
  shape: custom
  side: 8
  spacing: 4
  count: 3
  columns: 2
  followers:
    - {name: a, x: -3, y: 2}
    - {name: b, x: -2, y: -1, leader: a}
sim:
  dt: 0.05
  duration: 200
  settle_time: 5
  seed: 42
)";
  const Scenario s = parse_scenario(text, kSource);
  EXPECT_EQ(s.leader.start.x, 1.5);
  EXPECT_EQ(s.leader.start.y, -2.5);
  EXPECT_EQ(s.leader.start.heading, deg_to_rad(10.0));
  EXPECT_EQ(s.leader.goal.x, 80.0);
  EXPECT_EQ(s.leader.goal.y, 20.0);
  EXPECT_EQ(s.leader.goal.heading, deg_to_rad(45.0));
  EXPECT_EQ(s.leader.path, PathKind::cubic);
  EXPECT_EQ(s.leader.max_speed, 1.25);
  EXPECT_EQ(s.leader.max_accel, 0.5);
  EXPECT_EQ(s.leader.time_scaling, TimeScaling::automatic);
  EXPECT_EQ(s.robot.wheel_base, 0.4);
  EXPECT_EQ(s.robot.max_wheel_speed, 3.0);
  EXPECT_EQ(s.robot.max_wheel_accel, 2.0);
  EXPECT_EQ(s.robot.min_separation, 0.5);
  EXPECT_EQ(s.formation.shape, FormationShape::custom);
  EXPECT_EQ(s.formation.side, 8.0);
  EXPECT_EQ(s.formation.spacing, 4.0);
  EXPECT_EQ(s.formation.count, 3);
  EXPECT_EQ(s.formation.columns, 2);
  ASSERT_EQ(s.formation.followers.size(), 2U);
  EXPECT_EQ(s.formation.followers[0].name, "a");
  EXPECT_EQ(s.formation.followers[0].offset, Eigen::Vector2d(-3.0, 2.0));
  EXPECT_EQ(s.formation.followers[0].parent, "leader");
  EXPECT_EQ(s.formation.followers[1].name, "b");
  EXPECT_EQ(s.formation.followers[1].offset, Eigen::Vector2d(-2.0, -1.0));
  EXPECT_EQ(s.formation.followers[1].parent, "a");
  EXPECT_EQ(s.sim.dt, 0.05);
  ASSERT_TRUE(s.sim.duration.has_value());
  EXPECT_EQ(*s.sim.duration, 200.0);
  EXPECT_EQ(s.sim.settle_time, 5.0);
  EXPECT_EQ(s.sim.seed, 42U);
}

TEST(ScenarioFile, RoutesListsAndOtherSectionsParse) {
  const std::string text = R"(leader:
  path: hermite
  waypoints: [{x: 40, y: 10}, {x: 60, y: 30, heading_deg: 45}]
formation: {shape: wedge, count: 4, spacing: 3}
uwb:
  anchors: [[0, 0, 2], [50, 0, 2], [0, 50, 2]]
  rate: 20
control: {mode: open_loop, wheels: feedforward_only}
faults:
  pushes: [{robot: f2, time: 12, dx: 0, dy: 0.5}]
)";
  const Scenario s = parse_scenario(text, kSource);
  EXPECT_EQ(s.leader.path, PathKind::hermite);
  ASSERT_EQ(s.leader.waypoints.size(), 2U);
  EXPECT_EQ(s.leader.waypoints[0].x, 40.0);
  EXPECT_FALSE(s.leader.waypoints[0].heading.has_value());
  ASSERT_TRUE(s.leader.waypoints[1].heading.has_value());
  EXPECT_EQ(*s.leader.waypoints[1].heading, deg_to_rad(45.0));
  EXPECT_EQ(s.formation.shape, FormationShape::wedge);
  EXPECT_EQ(s.formation.count, 4);
  ASSERT_EQ(s.uwb.anchors.size(), 3U);
  EXPECT_EQ(s.uwb.anchors[1], Eigen::Vector3d(50.0, 0.0, 2.0));
  EXPECT_EQ(s.uwb.rate, 20.0);
  EXPECT_EQ(s.control.mode, ControlMode::open_loop);
  EXPECT_EQ(s.wheels, WheelControlMode::feedforward_only);
  ASSERT_EQ(s.faults.pushes.size(), 1U);
  EXPECT_EQ(s.faults.pushes[0].robot, "f2");
  EXPECT_EQ(s.faults.pushes[0].displacement, Eigen::Vector2d(0.0, 0.5));
  // A list of followers without a shape means the custom shape.
  const Scenario custom = parse_scenario("formation:\n  followers: [{name: solo, x: -4, y: 0}]\n", kSource);
  EXPECT_EQ(custom.formation.shape, FormationShape::custom);
}

TEST(ScenarioFile, MalformedYamlNamesTheFileAndLine) {
  const Refusal r = refuse("leader:\n  max_speed: 1\n  start: {x: 1, y: 2\nrobot:\n  wheel_base: 0.5\n");
  ASSERT_TRUE(r.refused);
  EXPECT_EQ(r.what.rfind(std::string(kSource) + ":", 0), 0U) << r.what;
  EXPECT_GE(r.line, 3) << r.what;  // the unclosed flow mapping opened on line 3
  EXPECT_NE(r.what.find(":" + std::to_string(r.line) + ":"), std::string::npos) << r.what;
  EXPECT_NE(r.what.find("malformed YAML"), std::string::npos) << r.what;
  // A tab for indentation, and a bad nesting.
  EXPECT_TRUE(refuse("leader:\n\tmax_speed: 1\n").refused);
  EXPECT_TRUE(refuse("leader: [1, 2\n").refused);
}

TEST(ScenarioFile, UnknownKeySuggestsTheNearestKnownOne) {
  expect_refusal("# a comment\nleader:\n  max_sped: 1.5\n", 3, "leader.max_sped", "did you mean \"leader.max_speed\"");
  expect_refusal("robot:\n  wheel_base: 0.5\n  max_wheel_sped: 2\n", 3, "robot.max_wheel_sped",
                 "did you mean \"robot.max_wheel_speed\"");
  expect_refusal("leader:\n  start:\n    headng_deg: 20\n", 3, "leader.start.headng_deg",
                 "did you mean \"leader.start.heading_deg\"");
  expect_refusal("\nformaton:\n  side: 3\n", 2, "formaton", "did you mean \"formation\"");
  // Nothing close: the message lists the known keys instead.
  expect_refusal("sim:\n  zzzzzzzzzzzz: 1\n", 2, "sim.zzzzzzzzzzzz", "dt");
  expect_refusal("formation:\n  followers:\n    - {name: a, x: -1, why: 2}\n", 3, "formation.followers[0].why");
}

TEST(ScenarioFile, KeySetTwiceIsRefused) {
  // YAML mapping keys are unique; yaml-cpp would silently keep one of the two values.
  expect_refusal("leader:\n  max_speed: 1\n  max_accel: 0.5\n  max_speed: 2\n", 4, "leader.max_speed",
                 "first on line 2");
  expect_refusal("sim:\n  dt: 0.05\nsim:\n  dt: 0.02\n", 3, "sim", "first on line 1");
  expect_refusal("formation:\n  followers:\n    - {name: a, x: -1, x: -2}\n", 3, "formation.followers[0].x");
}

TEST(ScenarioFile, WrongTypeIsRefused) {
  expect_refusal("leader:\n  max_speed: fast\n", 2, "leader.max_speed", "fast");
  expect_refusal("leader:\n  start:\n    x: [1, 2]\n", 3, "leader.start.x");
  expect_refusal("formation:\n  count: 2.5\n  shape: line\n", 2, "formation.count", "2.5");
  expect_refusal("leader: 5\n", 1, "leader");
  expect_refusal("sim:\n  seed: -3\n", 2, "sim.seed");
}

TEST(ScenarioFile, NonPositiveSpeedsAccelerationsLengthsAndStepsAreRefused) {
  expect_refusal("leader:\n  max_speed: 0\n", 2, "leader.max_speed", "greater than 0");
  expect_refusal("leader:\n  max_speed: -1\n", 2, "leader.max_speed", "-1");
  expect_refusal("leader:\n  max_accel: 0\n", 2, "leader.max_accel");
  expect_refusal("leader:\n\n  max_accel: -0.25\n", 3, "leader.max_accel");
  expect_refusal("robot:\n  wheel_base: 0\n", 2, "robot.wheel_base");
  expect_refusal("robot:\n  max_wheel_speed: -2\n", 2, "robot.max_wheel_speed");
  expect_refusal("robot:\n  max_wheel_accel: 0\n", 2, "robot.max_wheel_accel");
  expect_refusal("formation:\n  side: 0\n", 2, "formation.side");
  expect_refusal("formation:\n  shape: line\n  spacing: -1\n", 3, "formation.spacing");
  expect_refusal("formation:\n  shape: column\n  count: 0\n", 3, "formation.count");
  expect_refusal("sim:\n  dt: 0\n", 2, "sim.dt");
  expect_refusal("sim:\n  dt: -0.01\n", 2, "sim.dt");
}

TEST(ScenarioFile, NanAndInfinityAreRefused) {
  expect_refusal("leader:\n  start:\n    x: .nan\n", 3, "leader.start.x", "finite");
  expect_refusal("leader:\n  max_speed: .nan\n", 2, "leader.max_speed");
  expect_refusal("leader:\n  goal:\n    heading_deg: .NaN\n", 3, "leader.goal.heading_deg");
  expect_refusal("sim:\n  dt: .nan\n", 2, "sim.dt");
  expect_refusal("leader:\n  max_accel: .inf\n", 2, "leader.max_accel");
}

TEST(ScenarioFile, StartEqualToGoalIsRefused) {
  expect_refusal("leader:\n  start: {x: 5, y: 5}\n  goal: {x: 5, y: 5}\n", 3, "leader.goal", "equals the start");
}

TEST(ScenarioFile, UnknownEnumValueIsRefusedWithASuggestion) {
  expect_refusal("formation:\n  shape: triangel\n", 2, "formation.shape", "did you mean \"triangle\"");
  expect_refusal("leader:\n  path: cubik\n", 2, "leader.path", "cubic");
  expect_refusal("leader:\n  time_scaling: sometimes\n", 2, "leader.time_scaling", "auto");
}

TEST(ScenarioFile, CubicOutsideItsDomainIsRefused) {
  // The paper's Fig. 6 headings with the goal toward +x.
  expect_refusal("leader:\n  start:\n    heading_deg: 130\n  goal:\n    heading_deg: 80\n", 3,
                 "leader.start.heading_deg", "outside the cubic path's domain");
  expect_refusal("leader:\n  goal:\n    heading_deg: 95\n", 3, "leader.goal.heading_deg", "hermite");
  // x2 == x1 with the goal elsewhere: y(x) cannot get there.
  expect_refusal("leader:\n  goal:\n    x: 0\n    y: 40\n", 3, "leader.goal.x");
}

TEST(ScenarioFile, FollowerTreeErrorsNameTheFollower) {
  expect_refusal("formation:\n  followers:\n    - {name: a, x: -1, y: 0}\n    - {name: b, x: -1, y: 0, leader: ghost}\n", 4,
                 "formation.followers[1].leader", "ghost");
  expect_refusal("formation:\n  followers:\n    - {name: a, x: -1, y: 0}\n    - {name: a, x: -2, y: 0}\n", 4,
                 "formation.followers[1].name", "\"a\"");
  expect_refusal("formation:\n  shape: line\n  followers: [{name: a, x: -1, y: 0}]\n", 3, "formation.followers", "custom");
}

TEST(ScenarioFile, LoadScenarioNamesThePath) {
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) /
                                    ("formation_test_scenario_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::filesystem::path good = dir / "good.yaml";
  const std::filesystem::path bad = dir / "bad.yaml";
  std::ofstream(good) << "leader:\n  max_speed: 0.75\n";
  std::ofstream(bad) << "leader:\n  max_speed: 0.75\n  max_sped: 1\n";
  EXPECT_EQ(load_scenario(good).leader.max_speed, 0.75);
  try {
    static_cast<void>(load_scenario(bad));
    ADD_FAILURE() << "bad.yaml was accepted";
  } catch (const ScenarioError& error) {
    EXPECT_EQ(std::string(error.what()).rfind(bad.string() + ":3: leader.max_sped: ", 0), 0U) << error.what();
  }
  try {
    static_cast<void>(load_scenario(dir / "missing.yaml"));
    ADD_FAILURE() << "a missing file was accepted";
  } catch (const ScenarioError& error) {
    EXPECT_NE(std::string(error.what()).find("missing.yaml"), std::string::npos) << error.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(ScenarioFile, NearestKey) {
  const std::vector<std::string> keys{"max_speed", "max_accel", "start", "goal"};
  EXPECT_EQ(nearest_key("max_sped", keys), "max_speed");
  EXPECT_EQ(nearest_key("max_acel", keys), "max_accel");
  EXPECT_EQ(nearest_key("gaol", keys), "goal");
  EXPECT_EQ(nearest_key("completely_different", keys), "");
}

TEST(ScenarioFile, KeyTableIsUniqueAndDocumented) {
  std::vector<std::string> seen;
  for (const KeyDoc& doc : scenario_keys()) {
    EXPECT_EQ(std::count(seen.begin(), seen.end(), doc.key), 0) << doc.key;
    seen.push_back(doc.key);
    EXPECT_FALSE(doc.default_value.empty()) << doc.key;
  }
  for (const char* key : {"leader.start.x", "leader.start.heading_deg", "leader.goal.heading_deg", "leader.path",
                          "leader.max_speed", "leader.max_accel", "robot.wheel_base", "robot.max_wheel_speed",
                          "formation.shape", "formation.side", "formation.followers", "sim.dt"}) {
    EXPECT_EQ(std::count(seen.begin(), seen.end(), std::string(key)), 1) << key;
  }
}

}  // namespace
}  // namespace formation::io
