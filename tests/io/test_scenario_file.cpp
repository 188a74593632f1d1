// Scenario files: every key parses into its field, the default file reads back to the defaults, and
// every refusal names the file, the line and the key.

#include "formation/io/scenario_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/core/parameters.hpp"
#include "formation/core/validation.hpp"
#include "formation/io/run_files.hpp"
#include "formation/sim/scenario.hpp"
#include "support/expect_parameter_error.hpp"
#include "support/expect_scenario_error.hpp"

namespace formation::io {
namespace {

constexpr const char* kSource = "test.yaml";

// Every numeric field compared exactly through its key's declaration (the YAML → double conversion must be
// lossless); the rest (choices, lists) through the scenario's JSON.
void expect_same_scenario(const ScenarioFile& a, const ScenarioFile& b) {
  ScenarioFile x = a;
  ScenarioFile y = b;
  for (const Key<ScenarioFile>& key : ScenarioFile::keys()) {
    switch (key.kind) {
      case KeyKind::real:
      case KeyKind::angle: EXPECT_EQ(key.real(x), key.real(y)) << key.name; break;
      case KeyKind::integer: EXPECT_EQ(key.integer(x), key.integer(y)) << key.name; break;
      case KeyKind::optional_real: EXPECT_EQ(key.optional(x), key.optional(y)) << key.name; break;
      case KeyKind::seed: EXPECT_EQ(key.seed(x), key.seed(y)) << key.name; break;
      case KeyKind::choice:
      case KeyKind::list: break;
    }
  }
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
  test_support::expect_scenario_error(text, kSource, line, key,
                                      also.empty() ? std::vector<std::string>{} : std::vector{also});
}

TEST(ScenarioFile, EmptyFileIsTheDefaultScenario) {
  expect_same_scenario(parse_scenario_file("", kSource), ScenarioFile{});
  expect_same_scenario(parse_scenario_file("# only a comment\n", kSource), ScenarioFile{});
}

TEST(ScenarioFile, DefaultFileParsesBackToExactlyTheDefaults) {
  const std::string text = default_scenario_yaml();
  expect_same_scenario(parse_scenario_file(text, "default.yaml"), ScenarioFile{});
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
      expect_same_scenario(parse_scenario_file(text, kSource), ScenarioFile{});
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
  expect_refusal(
      "formation:\n  followers:\n    - {name: a, x: -1, y: 0}\n    - {name: b, x: -1, y: 0, leader: ghost}\n", 4,
      "formation.followers[1].leader", "ghost");
  expect_refusal("formation:\n  followers:\n    - {name: a, x: -1, y: 0}\n    - {name: a, x: -2, y: 0}\n", 4,
                 "formation.followers[1].name", "\"a\"");
  expect_refusal("formation:\n  shape: line\n  followers: [{name: a, x: -1, y: 0}]\n", 3, "formation.followers",
                 "custom");
}

TEST(ScenarioFile, LoadScenarioNamesThePath) {
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / ("formation_test_scenario_" + std::to_string(::getpid()));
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

// ---------------------------------------------------------------------------------------------------
// Hardening: YAML that would be misread, values outside their key's range, lists past their
// limit, names that would break the files they go into, paths that are not files.

// A refusal that names no key (the whole file): "file:line: message".
void expect_file_refusal(const std::string& text, int line, const std::string& message) {
  const Refusal r = refuse(text);
  ASSERT_TRUE(r.refused) << "accepted:\n" << text;
  EXPECT_EQ(r.line, line) << r.what;
  EXPECT_EQ(r.key, "") << r.what;
  const std::string head = std::string(kSource) + ":" + std::to_string(line) + ": ";
  EXPECT_EQ(r.what.rfind(head, 0), 0U) << r.what << "\nexpected to start with: " << head;
  EXPECT_NE(r.what.find(message), std::string::npos) << r.what << "\nexpected to mention: " << message;
}

TEST(ScenarioFile, ASecondYamlDocumentIsRefused) {
  expect_file_refusal("leader:\n  max_speed: 1.0\n---\nleader:\n  max_speed: 2.0\n", 3,
                      "a second YAML document (after the first one's end, `---` or `...`) is not read");
  expect_file_refusal("leader:\n  max_speed: 1.0\n...\nsim: {dt: 0.05}\n", 4, "a second YAML document");
  expect_file_refusal("# one\n---\nleader: {max_speed: 1.0}\n--- # two\n- 1\n", 4, "a second YAML document");
  // Even an empty first document does not hide a second one.
  expect_file_refusal("---\n---\nleader: {max_speed: 1.5}\n", 2, "a second YAML document");
  // An empty second document too: a trailing `---` starts one.
  expect_file_refusal("leader:\n  max_speed: 1.5\n---\n# nothing more\n", 3, "a second YAML document");
  // One document, with its optional markers, is read as before.
  EXPECT_EQ(parse_scenario("---\nleader:\n  max_speed: 1.5\n", kSource).leader.max_speed, 1.5);
  EXPECT_EQ(
      parse_scenario("# a comment first\n--- # the start\nleader:\n  max_speed: 1.5\n...\n", kSource).leader.max_speed,
      1.5);
  EXPECT_EQ(parse_scenario("---\n", kSource).leader.max_speed, Scenario{}.leader.max_speed);
}

TEST(ScenarioFile, ADocumentThatIsNotAMappingIsRefused) {
  expect_file_refusal("- leader\n- robot\n", 1, "the document must be a YAML mapping with keys leader, robot");
  expect_file_refusal("just text\n", 1, "the document must be a YAML mapping");
}

TEST(ScenarioFile, AQuotedStringWhereANumberIsRequiredIsRefused) {
  expect_refusal("leader:\n  max_speed: \"1.0\"\n", 2, "leader.max_speed",
                 "expected a number, got the quoted string \"1.0\"");
  expect_refusal("formation:\n  shape: line\n  count: '3'\n", 3, "formation.count",
                 "expected an integer, got the quoted string \"3\"");
  expect_refusal("sim:\n  seed: \"7\"\n", 2, "sim.seed",
                 "expected a non-negative integer, got the quoted string \"7\"");
  expect_refusal("leader:\n  start: {x: !!str 1, y: 0}\n", 2, "leader.start.x", "quoted string \"1\"");
  expect_refusal("leader:\n  path: hermite\n  waypoints: [{x: '40', y: 10}]\n", 3, "leader.waypoints[0].x", "quoted");
  expect_refusal("uwb:\n  anchors: [[0, 0, 2], [50, \"0\", 2], [0, 50, 2]]\n", 2, "uwb.anchors[1][1]", "quoted");
  expect_refusal("faults:\n  anchor_failures: [{anchor: \"1\", time: 5}]\n", 2, "faults.anchor_failures[0].anchor",
                 "quoted");
  expect_refusal("formation:\n  followers: [{name: a, x: \"-3\"}]\n", 2, "formation.followers[0].x", "quoted");
  // Plain numbers stay accepted, and a quoted name or choice is a string as it should be.
  const Scenario s = parse_scenario(
      "leader:\n  max_speed: 1.0\n  max_accel: 5e-1\nformation:\n  shape: \"line\"\n  count: 3\n"
      "faults:\n  pushes: [{robot: 'f2', time: 12}]\n",
      kSource);
  EXPECT_EQ(s.leader.max_speed, 1.0);
  EXPECT_EQ(s.leader.max_accel, 0.5);
  EXPECT_EQ(s.formation.shape, FormationShape::line);
  EXPECT_EQ(s.formation.count, 3);
  EXPECT_EQ(s.faults.pushes.at(0).robot, "f2");
}

TEST(ScenarioFile, AValueOutsideItsRangeIsRefusedWithTheLimit) {
  expect_refusal("leader:\n  max_speed: 1e+308\n", 2, "leader.max_speed", "1e+308 m/s must be at most 100 m/s");
  expect_refusal("motor:\n  resistance: 1e308\n", 2, "motor.resistance", "1e+308 ohm must be at most 1000 ohm");
  expect_refusal("motor:\n  resistance: 1e-300\n", 2, "motor.resistance", "1e-300 ohm must be at least 0.001 ohm");
  expect_refusal("pid:\n  kp: 1e308\n", 2, "pid.kp", "1e+308 V/(m/s) must be at most 10000 V/(m/s)");
  expect_refusal("ekf:\n  initial_position_std: 1e308\n", 2, "ekf.initial_position_std", "must be at most 1000 m");
  expect_refusal("formation:\n  side: 1e300\n", 2, "formation.side", "1e+300 m must be at most 10000 m");
  expect_refusal("formation:\n  followers: [{name: a, x: -1e5, y: 0}]\n", 2, "formation.followers[0].x",
                 "-100000 m must be at least -10000 m");
  expect_refusal("faults:\n  pushes:\n    - {robot: left, time: 5, dy: 1e308}\n", 3, "faults.pushes[0].dy",
                 "1e+308 m must be at most 10000 m");
  expect_refusal("faults:\n  pushes:\n    - {robot: left, time: 2e6}\n", 3, "faults.pushes[0].time",
                 "2000000 s must be at most 1e6 s");
  expect_refusal("leader:\n  start:\n    heading_deg: 720\n", 3, "leader.start.heading_deg",
                 "720 deg must be at most 360 deg");
  expect_refusal("leader:\n  goal: {x: 2e6, y: 0}\n", 2, "leader.goal.x", "2000000 m must be at most 1e6 m");
  expect_refusal("uwb:\n  anchors: [[0, 0, 2], [5e6, 0, 2], [0, 50, 2]]\n", 2, "uwb.anchors[1][0]",
                 "must be at most 1e6 m");
  expect_refusal("formation:\n  shape: grid\n  columns: 20000\n", 3, "formation.columns",
                 "20000 must be at most 10000");
  // A denormal step, and durations of 1e300 and 1e-300 s.
  expect_refusal("sim:\n  dt: 4.9e-324\n", 2, "sim.dt", "s must be at least 1e-5 s");
  expect_refusal("sim:\n  duration: 1e300\n", 2, "sim.duration", "1e+300 s must be at most 1e6 s");
  expect_refusal("sim:\n  duration: 1e-300\n", 2, "sim.duration", "1e-300 s must be at least 1e-5 s");
  expect_refusal("sim:\n  settle_time: 1e9\n", 2, "sim.settle_time", "must be at most 1e5 s");
  // What validate() refused before the ranges existed keeps its words.
  expect_refusal("sim:\n  dt: 0.2\n", 2, "sim.dt", "0.2 s must be at most 0.1 s");
  expect_refusal("motor:\n  resistance: 0\n", 2, "motor.resistance", "0 must be greater than 0");
  expect_refusal("pid:\n  kp: -1\n", 2, "pid.kp", "-1 must be at least 0");
  expect_refusal("pid:\n  setpoint_weight: 2\n", 2, "pid.setpoint_weight", "2 must be within [0, 1]");
  expect_refusal("uwb:\n  loss_probability: 1\n", 2, "uwb.loss_probability", "1 must be within [0, 1)");
  expect_refusal("formation:\n  shape: line\n  count: 50001\n", 3, "formation.count",
                 "50001 must be within [1, 50000]");
  expect_refusal("formation:\n  shape: grid\n  columns: 0\n", 3, "formation.columns", "0 must be at least 1");
}

TEST(ScenarioFile, RangesThatDependOnAnotherKey) {
  // At least one step.
  expect_refusal("sim:\n  dt: 0.05\n  duration: 0.01\n", 3, "sim.duration",
                 "0.01 s is shorter than one step (sim.dt = 0.05 s)");
  EXPECT_EQ(parse_scenario("sim:\n  dt: 0.05\n  duration: 0.05\n", kSource).sim.duration, 0.05);
  // At most one UWB fix per control step.
  expect_refusal("sim:\n  dt: 0.01\nuwb:\n  rate: 200\n", 4, "uwb.rate",
                 "200 Hz is more than one fix per control step: at most 1/sim.dt = 100 Hz");
  EXPECT_EQ(parse_scenario("uwb:\n  rate: 100\n", kSource).uwb.rate, 100.0);
  EXPECT_EQ(parse_scenario("sim:\n  dt: 0.001\nuwb:\n  rate: 1000\n", kSource).uwb.rate, 1000.0);
  // A parent's broadcasts: at most one per control step, a whole number of steps apart.
  expect_refusal("sim:\n  dt: 0.01\ncontrol:\n  broadcast_rate: 200\n", 4, "control.broadcast_rate",
                 "200 Hz is more than one broadcast per control step: at most 1/sim.dt = 100 Hz");
  expect_refusal("control:\n  broadcast_rate: 40\n", 2, "control.broadcast_rate",
                 "40 Hz is not a whole number of control steps per broadcast (1/(rate x sim.dt) = 2.5): 1/sim.dt "
                 "divided by a whole number, e.g. 100, 50 or 10 Hz");
  expect_refusal("control:\n  broadcast_rate: 0\n", 2, "control.broadcast_rate");
  EXPECT_EQ(parse_scenario("control:\n  broadcast_rate: 100\n", kSource).control.broadcast_rate, 100.0);
  EXPECT_EQ(parse_scenario("control:\n  broadcast_rate: 12.5\n", kSource).control.broadcast_rate, 12.5);
  EXPECT_EQ(parse_scenario("control:\n  broadcast_rate: null\n", kSource).control.broadcast_rate, std::nullopt);
}

TEST(ScenarioFile, OutputKeysSelectRowsAndRefuseWhatCannotBeWritten) {
  const ScenarioFile chosen = parse_scenario_file("output:\n  rate: 2\n  robots: [leader, left]\n", kSource);
  EXPECT_EQ(chosen.output.rate, 2.0);
  EXPECT_EQ(chosen.output.robots, (std::vector<std::string>{"leader", "left"}));
  EXPECT_TRUE(parse_scenario_file("output:\n  robots: all\n", kSource).output.robots.empty());
  expect_refusal("output:\n  robots: everyone\n", 2, "output.robots", "expected all or a list of robot names");
  expect_refusal("output:\n  robots: [leader, 1abc]\n", 2, "output.robots[1]", "is not a robot name");
  expect_refusal("output:\n  robots: [left, left]\n", 2, "output.robots[1]", "left is listed twice");
  expect_refusal("output:\n  robots: [leader, zed]\n", 2, "output.robots[1]", "zed is not a robot of the formation");
  expect_refusal("output:\n  rate: -1\n", 2, "output.rate");
  expect_refusal("sim:\n  dt: 0.01\noutput:\n  rate: 200\n", 4, "output.rate",
                 "200 Hz is more than one row per sim.dt step: at most 100 Hz");
  expect_refusal("robot:\n  radius: 0\n", 2, "robot.radius");

  // Against a plan: the stride of the rate, the robots by name, and no more rows than robots.csv may hold.
  const Scenario scenario;
  OutputParams output;
  output.rate = 10.0;
  output.robots = {"right", "leader"};
  const Plan plan = plan_scenario(scenario);
  const io::RowSelection rows = io::row_selection(output, scenario, plan);
  EXPECT_EQ(rows.stride, 10U);
  EXPECT_EQ(rows.robots, (std::vector<bool>{true, false, true}));
  EXPECT_EQ(io::row_selection({}, scenario, plan).stride, 1U);
  EXPECT_TRUE(io::row_selection({}, scenario, plan).robots.empty());
  output.robots = {"leader", "nobody"};
  test_support::expect_parameter_message([&] { static_cast<void>(io::row_selection(output, scenario, plan)); },
                                         "output.robots[1]", "nobody is not a robot of the formation");
  Scenario endless;
  endless.sim.duration = 1e6;  // 10^8 steps of three robots
  test_support::expect_parameter_error([&] { static_cast<void>(io::row_selection({}, endless, plan)); }, "output.rate",
                                       "300000006 rows",
                                       "(limit 20000000); set a lower output.rate or list output.robots");
  output.robots.clear();
  output.rate = 0.01;
  EXPECT_EQ(io::row_selection(output, endless, plan).stride, 10000U);
}

// The output keys are io's, checked with the file (ScenarioFile::validate) and not with the Scenario: the
// same refusals for a file set in code as for one read.
TEST(ScenarioFile, TheOutputKeysAreCheckedWithTheFileAgainstItsScenario) {
  ScenarioFile file;
  file.output.robots = {"leader", "zed"};
  EXPECT_NO_THROW(file.scenario.validate());
  test_support::expect_parameter_message([&] { file.validate(); }, "output.robots[1]",
                                         "zed is not a robot of the formation");
  file.output.robots = {"right", "right"};
  test_support::expect_parameter_message([&] { file.validate(); }, "output.robots[1]", "right is listed twice");
  file.output.robots = {"right", "leader", "left"};
  file.scenario.sim.dt = 0.1;
  file.output.rate = 20.0;
  test_support::expect_parameter_message([&] { file.validate(); }, "output.rate",
                                         "20 Hz is more than one row per sim.dt step: at most 10 Hz");
  file.output.rate = 10.0;
  EXPECT_NO_THROW(file.validate());
  file.output.rate = 2e5;
  test_support::expect_parameter_message([&] { file.validate(); }, "output.rate", "200000 Hz must be at most 1e5 Hz");
  // What only the simulation needs reads the same file, and refuses it all the same.
  const std::string text = "sim:\n  dt: 0.1\noutput:\n  rate: 20\n";
  EXPECT_THROW(static_cast<void>(parse_scenario(text, kSource)), ScenarioError);
  EXPECT_THROW(static_cast<void>(parse_scenario_file(text, kSource)), ScenarioError);
  const std::string good = "sim:\n  dt: 0.1\noutput:\n  rate: 5\n  robots: [left]\n";
  const ScenarioFile read = parse_scenario_file(good, kSource);
  EXPECT_EQ(read.output.robots, std::vector<std::string>{"left"});
  expect_same_scenario({parse_scenario(good, kSource), read.output}, read);
}

// The file's keys are the Scenario's, in its order, with the output keys after the sim keys (where
// `formation scenario` prints them).
TEST(ScenarioFile, ItsKeysAreTheScenariosWithTheOutputKeysAfterTheSimKeys) {
  std::vector<std::string> names;
  for (const Key<ScenarioFile>& key : ScenarioFile::keys()) names.push_back(key.name);
  std::vector<std::string> scenario;
  for (const Key<Scenario>& key : Scenario::keys()) scenario.push_back(key.name);
  const auto output = std::find(names.begin(), names.end(), "output.rate");
  ASSERT_NE(output, names.end());
  ASSERT_EQ(*(output + 1), "output.robots");
  EXPECT_EQ(*(output - 1), "sim.seed");
  EXPECT_EQ(*(output + 2), "uwb.anchors");
  names.erase(output, output + 2);
  EXPECT_EQ(names, scenario);
}

// The key table's range ("[0.001, 100]", "null or [1e-5, 1e6]; at least sim.dt") as [low, high]:
// the texts of the two limits and whether the upper one is excluded.
struct TableRange {
  std::string low;
  std::string high;
  bool high_open{false};
};

std::optional<TableRange> table_range(const std::string& text) {
  const std::size_t open = text.find('[');
  const std::size_t comma = text.find(", ", open);
  const std::size_t close = text.find_first_of("])", comma);
  if (open == std::string::npos || comma == std::string::npos || close == std::string::npos) return std::nullopt;
  if (open > 0 && text.substr(0, open) != "null or ") return std::nullopt;  // a list: "at most N items; x in [...]"
  return TableRange{text.substr(open + 1, comma - open - 1), text.substr(comma + 2, close - comma - 2),
                    text[close] == ')'};
}

std::string yaml_number(double value) {
  std::ostringstream out;
  out.precision(17);
  out << value;
  return out.str();
}

// Every numeric key refuses the values just outside the range the key table documents, naming the
// limit as the table prints it, and accepts its limits themselves.
TEST(ScenarioFile, EveryNumericKeyEnforcesTheRangeOfTheKeyTable) {
  int checked = 0;
  for (const KeyDoc& doc : scenario_keys()) {
    const std::optional<TableRange> range = table_range(doc.range);
    if (!range || doc.key == "sim.seed") continue;
    ++checked;
    const bool integer = doc.default_value.find_first_of(".en") == std::string::npos;
    const double low = std::stod(range->low);
    const double high = std::stod(range->high);
    const int line = static_cast<int>(std::count(doc.key.begin(), doc.key.end(), '.')) + 1;
    const std::string unit = doc.unit.empty() ? "" : " " + doc.unit;
    const bool within = doc.key == "formation.count" || doc.key.find("probability") != std::string::npos ||
                        doc.key == "pid.setpoint_weight";
    const std::string interval = "[" + range->low + ", " + range->high + (range->high_open ? ")" : "]");

    const double above = integer ? high * 10.0 : (range->high_open ? high : high * 10.0);
    expect_refusal(nested(doc.key, yaml_number(above)), line, doc.key,
                   within ? "must be within " + interval : "must be at most " + range->high + unit);
    const double below = integer ? low - 1.0 : (low > 0.0 ? low / 10.0 : (low == 0.0 ? -1.0 : low * 10.0));
    expect_refusal(nested(doc.key, yaml_number(below)), line, doc.key,
                   within       ? "must be within " + interval
                   : low == 0.0 ? std::string("must be at least 0")
                                : "must be at least " + range->low + unit);

    // The limits themselves are accepted, where no other key's default refuses them (a cubic from
    // x = 1e6 back to the default goal, a duration shorter than the default step, a rate above 1/dt, a
    // shortest look-ahead beyond the longest).
    const std::vector<std::string> coupled{"leader.start.x",
                                           "leader.goal.x",
                                           "sim.duration",
                                           "uwb.rate",
                                           "output.rate",
                                           "control.broadcast_rate",
                                           "control.pursuit.min_lookahead_dist",
                                           "control.pursuit.max_lookahead_dist"};
    if (std::find(coupled.begin(), coupled.end(), doc.key) != coupled.end()) continue;
    for (const double limit : {low, high}) {
      if (limit == high && range->high_open) continue;
      const std::string text = nested(doc.key, limit == low ? range->low : range->high);
      try {
        static_cast<void>(parse_scenario(text, kSource));
      } catch (const std::exception& error) {
        ADD_FAILURE() << doc.key << " = " << limit << " (its limit) was refused: " << error.what();
      }
    }
  }
  EXPECT_GT(checked, 60);
}

// Every real and integer key refuses NaN, infinity, zero and -1 wherever its declared range does, in the
// range's own words, and names the file's line and the key.
TEST(ScenarioFile, EveryNumericKeyRefusesWhatItsDeclaredRangeRefuses) {
  int checked = 0;
  for (const Key<ScenarioFile>& key : ScenarioFile::keys()) {
    if (key.kind != KeyKind::real && key.kind != KeyKind::integer) continue;
    const int line = static_cast<int>(std::count(key.name.begin(), key.name.end(), '.')) + 1;
    const std::vector<std::pair<std::string, double>> values =
        key.kind == KeyKind::real ? std::vector<std::pair<std::string, double>>{{".nan", std::nan("")},
                                                                                {".inf", HUGE_VAL},
                                                                                {"0", 0.0},
                                                                                {"-1", -1.0}}
                                  : std::vector<std::pair<std::string, double>>{{"0", 0.0}, {"-1", -1.0}};
    for (const auto& [text, value] : values) {
      const std::string refusal = key.range.refusal(value, key.unit);
      if (refusal.empty()) continue;
      ++checked;
      expect_refusal(nested(key.name, text), line, key.name, refusal);
    }
  }
  EXPECT_GT(checked, 150);
}

TEST(ScenarioFile, ListsLongerThanTheirLimitAreRefused) {
  const auto items = [](std::size_t count, const std::string& item) {
    std::string out = "[";
    for (std::size_t i = 0; i < count; ++i) out += (i == 0 ? "" : ", ") + item;
    return out + "]";
  };
  expect_refusal("leader:\n  path: hermite\n  waypoints: " + items(1001, "{x: 1, y: 2}") + "\n", 3, "leader.waypoints",
                 "1001 items given, at most 1000 are allowed");
  expect_refusal("formation:\n  followers: " + items(10001, "{name: a}") + "\n", 2, "formation.followers",
                 "10001 items given, at most 10000 are allowed");
  expect_refusal("uwb:\n  anchors: " + items(65, "[0, 0, 0]") + "\n", 2, "uwb.anchors",
                 "65 items given, at most 64 are allowed");
  for (const char* list : {"pushes", "anchor_failures", "outliers"}) {
    expect_refusal(std::string("faults:\n  ") + list + ": " + items(1001, "{}") + "\n", 2,
                   std::string("faults.") + list, "1001 items given, at most 1000 are allowed");
  }
}

// The largest scenario the lists allow is read (within kMaxScenarioNodes); more nodes than that are
// refused by the streaming count before any node is built.
TEST(ScenarioFile, TheLargestScenarioLoadsAndMoreNodesAreRefused) {
  std::ostringstream text;
  text << "leader:\n  path: hermite\n  goal: {x: 20000, y: 0, heading_deg: 0}\n  start: {heading_deg: 0}\n  "
          "waypoints:\n";
  for (int i = 1; i <= 1000; ++i) text << "    - {x: " << 10 * i << ", y: " << (i % 2) << ", heading_deg: 0}\n";
  text << "formation:\n  followers:\n";
  for (int i = 1; i <= 10000; ++i) {
    text << "    - {name: f" << i << ", x: " << -(i % 100) - 1 << ", y: " << i / 100 << ", leader: leader}\n";
  }
  text << "uwb:\n  anchors:\n";
  for (int i = 0; i < 64; ++i) {
    text << "    - [" << 100.0 * std::cos(i * 0.1) << ", " << 100.0 * std::sin(i * 0.1) << ", 3]\n";
  }
  text << "faults:\n  pushes:\n";
  for (int i = 0; i < 1000; ++i) text << "    - {robot: f" << i + 1 << ", time: " << i << ", dx: 0.5, dy: -0.5}\n";
  text << "  anchor_failures:\n";
  for (int i = 0; i < 1000; ++i) text << "    - {anchor: " << i % 64 << ", time: " << i << "}\n";
  text << "  outliers:\n";
  for (int i = 0; i < 1000; ++i) text << "    - {start: " << i << ", end: " << i + 1 << ", probability: 0.5}\n";
  const Scenario s = parse_scenario(text.str(), kSource);
  EXPECT_EQ(s.leader.waypoints.size(), 1000U);
  EXPECT_EQ(s.formation.followers.size(), 10000U);
  EXPECT_EQ(s.uwb.anchors.size(), 64U);
  EXPECT_EQ(s.faults.outliers.size(), 1000U);

  std::string flood = "sim:\n  seed: [";
  for (std::size_t i = 0; i <= kMaxScenarioNodes; ++i) flood += "1,";
  flood += "1]\n";
  expect_file_refusal(flood, 2, "more than 250000 YAML nodes");
}

TEST(ScenarioFile, RobotNamesMustBeRos2Tokens) {
  const auto follower = [](const std::string& name) {
    return "formation:\n  followers:\n    - {name: " + name + ", x: -3, y: 0}\n";
  };
  const std::string rule =
      "is not a robot name: a robot name is a letter, then letters, digits or '_', at most 64 characters";
  expect_refusal(follower("\"a,b\""), 3, "formation.followers[0].name", "\"a,b\" " + rule);
  expect_refusal(follower("'two words'"), 3, "formation.followers[0].name", "\"two words\" " + rule);
  expect_refusal(follower("'say \"hi\"'"), 3, "formation.followers[0].name", "\"say \\\"hi\\\"\" is not a robot name");
  expect_refusal(follower("a/b"), 3, "formation.followers[0].name", "\"a/b\" is not a robot name");
  expect_refusal(follower("1st"), 3, "formation.followers[0].name", "\"1st\" is not a robot name");
  expect_refusal(follower("_hidden"), 3, "formation.followers[0].name", "\"_hidden\" is not a robot name");
  expect_refusal(follower("robot-1"), 3, "formation.followers[0].name", "\"robot-1\" is not a robot name");
  expect_refusal(follower("\"\\u00e9t\\u00e9\""), 3, "formation.followers[0].name",
                 "\"\\xc3\\xa9t\\xc3\\xa9\" is not a robot name");
  expect_refusal(follower("''"), 3, "formation.followers[0].name", "must not be empty");
  expect_refusal(follower(std::string(65, 'a')), 3, "formation.followers[0].name",
                 "\"" + std::string(40, 'a') + "\"\u2026 (65 bytes) is not a robot name");
  // Control characters and newlines are escaped: the message stays one clean line.
  for (const auto& [yaml, escaped] : std::vector<std::pair<std::string, std::string>>{
           {"\"a\\nb\"", "\"a\\nb\""}, {"\"a\\x01b\"", "\"a\\x01b\""}, {"\"tab\\there\"", "\"tab\\there\""}}) {
    const Refusal r = refuse(follower(yaml));
    ASSERT_TRUE(r.refused) << yaml;
    EXPECT_EQ(r.key, "formation.followers[0].name") << r.what;
    EXPECT_NE(r.what.find(escaped + " is not a robot name"), std::string::npos) << r.what;
    EXPECT_TRUE(std::none_of(r.what.begin(), r.what.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20; }))
        << r.what;
  }
  // A name of thousands of characters is cut to 40 in the message.
  const Refusal long_name = refuse(follower(std::string(5000, 'x') + "!"));
  ASSERT_TRUE(long_name.refused);
  EXPECT_NE(long_name.what.find("\"" + std::string(40, 'x') + "\"\u2026 (5001 bytes)"), std::string::npos)
      << long_name.what;
  EXPECT_LT(long_name.what.size(), 300U) << long_name.what;
  // The other places a name appears: a follower's leader, a push's robot.
  expect_refusal("formation:\n  followers:\n    - {name: a, x: -3}\n    - {name: b, x: -6, leader: \"a b\"}\n", 4,
                 "formation.followers[1].leader", "\"a b\" is not a robot name");
  expect_refusal("faults:\n  pushes:\n    - {robot: \"left\\n\", time: 3}\n", 3, "faults.pushes[0].robot",
                 "\"left\\n\" is not a robot name");
  // The longest name and every kind of character allowed.
  const std::string longest = "R2_d2" + std::string(59, 'z');
  const Scenario s =
      parse_scenario(follower(longest) + "faults:\n  pushes: [{robot: " + longest + ", time: 1}]\n", kSource);
  EXPECT_EQ(s.formation.followers.at(0).name, longest);
}

TEST(ScenarioFile, AnUnknownKeyOfAnyBytesIsShownEscaped) {
  const Refusal control = refuse("leader:\n  \"max\\nspeed\\x01\": 1\n");
  ASSERT_TRUE(control.refused);
  EXPECT_EQ(control.key, "leader.\"max\\nspeed\\x01\"") << control.what;
  EXPECT_EQ(control.line, 2) << control.what;
  EXPECT_TRUE(std::none_of(control.what.begin(), control.what.end(), [](char c) {
    return static_cast<unsigned char>(c) < 0x20;
  })) << control.what;
  // (YAML allows implicit keys of up to 1024 characters; an explicit "? key" has no limit.)
  const Refusal long_key = refuse("sim:\n  ? " + std::string(100000, 'k') + "\n  : 1\n");
  ASSERT_TRUE(long_key.refused);
  EXPECT_NE(long_key.what.find("\u2026 (100000 bytes): unknown key"), std::string::npos)
      << long_key.what.substr(0, 200);
  EXPECT_LT(long_key.what.size(), 300U);
  // A plain typo still gets its suggestion.
  expect_refusal("leader:\n  max-speed: 1\n", 2, "leader.max-speed", "did you mean \"leader.max_speed\"");
}

// Parameters built in code meet the same rules in validate().
TEST(ScenarioFile, ValidateRefusesWhatTheFileWouldRefuse) {
  const auto expect_refused = [](const Scenario& s, const std::string& field) {
    try {
      s.validate();
      ADD_FAILURE() << field << " accepted";
    } catch (const ParameterError& error) {
      EXPECT_EQ(error.field(), field) << error.what();
    }
  };
  Scenario s;
  s.leader.max_speed = 1e308;
  expect_refused(s, "leader.max_speed");
  s = Scenario{};
  s.leader.start.heading = deg_to_rad(400.0);
  expect_refused(s, "leader.start.heading_deg");
  s = Scenario{};
  s.motor.nominal.resistance = 1e308;
  expect_refused(s, "motor.resistance");
  s = Scenario{};
  s.motor.right_mismatch.inductance = 1e-9;
  expect_refused(s, "motor.right_mismatch.inductance");
  s = Scenario{};
  s.pid.ki = 1e9;
  expect_refused(s, "pid.ki");
  s = Scenario{};
  s.ekf.initial_heading_std = 1e300;
  expect_refused(s, "ekf.initial_heading_std");
  s = Scenario{};
  s.control.gains.k_y = 1e300;
  expect_refused(s, "control.k_y");
  s = Scenario{};
  s.control.max_decel = 1e300;
  expect_refused(s, "control.max_decel");
  s = Scenario{};
  s.uwb.range_noise_std = 1e300;
  expect_refused(s, "uwb.range_noise_std");
  s = Scenario{};
  s.uwb.anchors.push_back({2e6, 0.0, 0.0});
  expect_refused(s, "uwb.anchors[4]");
  s = Scenario{};
  s.sim.dt = 1e-300;
  expect_refused(s, "sim.dt");
  s = Scenario{};
  s.sim.duration = 1e300;
  expect_refused(s, "sim.duration");
  s = Scenario{};
  s.uwb.rate = 1000.0;
  expect_refused(s, "uwb.rate");
  s = Scenario{};
  s.formation.shape = FormationShape::custom;
  s.formation.followers = {{"a\nb", {-3.0, 0.0}, "leader"}};
  expect_refused(s, "formation.followers[0].name");
  s.formation.followers = {{"a", {-3e5, 0.0}, "leader"}};
  expect_refused(s, "formation.followers[0].x");
  s = Scenario{};
  s.faults.pushes = {{"left,1", 3.0, {0.0, 1.0}}};
  expect_refused(s, "faults.pushes[0].robot");
  s.faults.pushes = {{"left", 3.0, {0.0, 1e300}}};
  expect_refused(s, "faults.pushes[0].dy");
  s = Scenario{};
  s.faults.outliers.assign(1001, OutlierBurst{0.0, 1.0, 0.5});
  expect_refused(s, "faults.outliers");
}

// A GoogleTest temporary folder of this test's own.
class ScenarioPath : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        std::filesystem::path(::testing::TempDir()) / ("formation_scenario_path_" + std::to_string(::getpid()) + "_" +
                                                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // The message of load_scenario's refusal, or "" when it loaded.
  static std::string refusal(const std::filesystem::path& path) {
    try {
      static_cast<void>(load_scenario(path));
    } catch (const ScenarioError& error) {
      EXPECT_EQ(error.line(), 0) << error.what();
      return error.what();
    }
    return "";
  }

  std::filesystem::path dir_;
};

TEST_F(ScenarioPath, OnlyRegularFilesAreRead) {
  EXPECT_EQ(refusal("/dev/zero"), "/dev/zero: not a regular file (a character device)");
  if (std::filesystem::exists("/dev/urandom")) {
    EXPECT_EQ(refusal("/dev/urandom"), "/dev/urandom: not a regular file (a character device)");
  }
  // A FIFO with no writer: opening it would block forever; it is refused without being opened.
  const std::filesystem::path fifo = dir_ / "scenario.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(refusal(fifo), fifo.string() + ": not a regular file (a FIFO)");
  EXPECT_EQ(refusal(dir_), dir_.string() + ": not a regular file (a directory)");
  // A symbolic link to a regular file is that file; a dangling one is a missing file.
  const std::filesystem::path target = dir_ / "target.yaml";
  std::ofstream(target) << "leader:\n  max_speed: 0.5\n";
  std::filesystem::create_symlink(target, dir_ / "link.yaml");
  EXPECT_EQ(load_scenario(dir_ / "link.yaml").leader.max_speed, 0.5);
  std::filesystem::create_symlink(dir_ / "nowhere.yaml", dir_ / "dangling.yaml");
  EXPECT_EQ(
      refusal(dir_ / "dangling.yaml").rfind((dir_ / "dangling.yaml").string() + ": cannot open the scenario file", 0),
      0U);
}

TEST_F(ScenarioPath, FilesBeyondTheSizeLimitAreRefusedBeforeReading) {
  EXPECT_EQ(kMaxScenarioFileBytes, 16U * 1024U * 1024U);
  const std::filesystem::path big = dir_ / "big.yaml";
  std::ofstream(big) << "leader:\n  max_speed: 0.5\n";
  std::filesystem::resize_file(big, kMaxScenarioFileBytes + 1);  // sparse: no disk, and never read
  EXPECT_EQ(refusal(big), big.string() + ": the file is 16777217 bytes (limit 16777216)");
  // At the limit exactly, a file is read: here one long comment.
  const std::filesystem::path full = dir_ / "full.yaml";
  {
    std::ofstream out(full);
    out << "leader:\n  max_speed: 0.5\n# " << std::string(kMaxScenarioFileBytes - 28, 'x') << "\n";
  }
  ASSERT_EQ(std::filesystem::file_size(full), kMaxScenarioFileBytes);
  EXPECT_EQ(load_scenario(full).leader.max_speed, 0.5);
}

TEST_F(ScenarioPath, LocateErrorPointsAnErrorAfterLoadingAtItsLine) {
  const std::filesystem::path file = dir_ / "late.yaml";
  std::ofstream(file)
      << "# refused by the planner, not by the loader\nleader:\n  max_speed: 0.01\nsim:\n  dt: 0.00001\n"
         "formation:\n  followers:\n    - {name: a, x: -3}\n    - {name: b, x: -6}\n";
  const Scenario scenario = load_scenario(file);
  try {
    static_cast<void>(plan_scenario(scenario));
    ADD_FAILURE() << "a plan of 3e9 samples was made";
  } catch (const ParameterError& error) {
    const ScenarioError located = locate_error(error, file);
    EXPECT_EQ(located.line(), 5) << located.what();
    EXPECT_EQ(located.key(), "sim.dt");
    EXPECT_EQ(std::string(located.what()).rfind(file.string() + ":5: sim.dt: ", 0), 0U) << located.what();
    EXPECT_NE(std::string(located.what()).find("samples"), std::string::npos) << located.what();
  }
  // A list item's key, a key the file does not set (its section's line, else none), a file gone.
  const ParameterError item("formation.followers[1].x", "-6 m is too far");
  EXPECT_EQ(std::string(locate_error(item, file).what()),
            file.string() + ":9: formation.followers[1].x: -6 m is too far");
  EXPECT_EQ(locate_error(ParameterError("sim.duration", "too long"), file).line(), 4);
  const ScenarioError nowhere = locate_error(ParameterError("uwb.rate", "too fast"), file);
  EXPECT_EQ(nowhere.line(), 0);
  EXPECT_EQ(std::string(nowhere.what()), file.string() + ": uwb.rate: too fast");
  const ScenarioError gone = locate_error(ParameterError("sim.dt", "too small"), dir_ / "gone.yaml");
  EXPECT_EQ(std::string(gone.what()), (dir_ / "gone.yaml").string() + ": sim.dt: too small");
  EXPECT_EQ(locate_error(ParameterError("sim.dt", "too small"), "/dev/zero").line(), 0);
}

// --- Every declared key (ScenarioFile::keys(), each part's keys() under its section) ---

// The key's dotted name is on this line of nested(): one line per section above it.
int nested_line(const std::string& key) { return 1 + static_cast<int>(std::count(key.begin(), key.end(), '.')); }

std::string shortest(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return {buffer, result.ptr};
}

// The refusal each wording promises, written from the words the key table documents.
std::string promised_refusal(const Range& range, double value, const std::string& unit) {
  const std::string v = format_value(value);
  const std::string u = unit.empty() ? "" : " " + unit;
  const bool below = value < range.min;
  if (range.words == Range::Words::within) {
    return v + " must be within [" + limit_text(range.min) + ", " + limit_text(range.max) +
           (range.max_open ? ")" : "]");
  }
  if (below && range.words == Range::Words::positive && value <= 0.0) return v + " must be greater than 0";
  if (below)
    return range.min == 0.0 ? v + " must be at least 0" : v + u + " must be at least " + limit_text(range.min) + u;
  return v + u + " must be at most " + limit_text(range.max) + u;
}

TEST(ScenarioKeys, EveryPartsKeyIsAScenarioKeyOnce) {
  std::vector<std::string> expected;
  const auto add = [&](const std::string& prefix, const auto& keys) {
    for (const auto& key : keys) expected.push_back(key.key(prefix));
  };
  add("leader", LeaderParams::keys());
  add("robot", RobotParams::keys());
  add("formation", FormationParams::keys());
  add("sim", SimParams::keys());
  add("output", OutputParams::keys());
  add("uwb", UwbParams::keys());
  add("motor", MotorConfig::keys());
  add("pid", WheelPidGains::keys());
  add("control", ControlParams::keys());
  add("ekf", EkfParams::keys());
  add("faults", FaultParams::keys());
  add("", ObstacleParams::keys());
  add("safety", SafetyParams::keys());
  expected.push_back("control.wheels");  // the Scenario's own key
  std::vector<std::string> declared;
  for (const Key<ScenarioFile>& key : ScenarioFile::keys()) declared.push_back(key.name);
  std::sort(expected.begin(), expected.end());
  std::sort(declared.begin(), declared.end());
  EXPECT_EQ(declared, expected);
  EXPECT_EQ(std::adjacent_find(declared.begin(), declared.end()), declared.end());
}

TEST(ScenarioKeys, EveryDeclaredKeyIsInTheTableAndTheDefaultFileAndReadsBackAtItsDefault) {
  const std::vector<KeyDoc> table = scenario_keys();
  const std::string text = default_scenario_yaml();
  const ScenarioFile defaults;
  ASSERT_EQ(table.size(), ScenarioFile::keys().size());
  for (std::size_t i = 0; i < table.size(); ++i) {
    const Key<ScenarioFile>& key = ScenarioFile::keys()[i];
    const KeyDoc& doc = table[i];
    EXPECT_EQ(doc.key, key.name);
    EXPECT_EQ(doc.unit, key.unit) << key.name;
    EXPECT_EQ(doc.meaning, key.doc) << key.name;
    EXPECT_EQ(doc.range, key.table_range()) << key.name;
    const std::string leaf = key.name.substr(key.name.rfind('.') + 1);
    const std::string line =
        std::string(2 * static_cast<std::size_t>(nested_line(key.name) - 1), ' ') + leaf + ": " + doc.default_value;
    EXPECT_NE(text.find("\n" + line), std::string::npos)
        << key.name << " is not in the default file as `" << line << "`";
    try {
      EXPECT_EQ(scenario_to_json(parse_scenario_file(nested(key.name, doc.default_value), kSource)),
                scenario_to_json(defaults))
          << key.name;
    } catch (const std::exception& error) {
      ADD_FAILURE() << key.name << " = " << doc.default_value << ": " << error.what();
    }
  }
}

// Just outside each finite bound of every numeric key (a seeded relative step of 1e-9 to 1e-3, one past
// an integer's bound, the bound itself when it is open): the loader refuses it with the declared words,
// and so does the scenario's validate() for a value set in code.
TEST(ScenarioKeys, AValueJustOutsideEveryDeclaredRangeIsRefusedInTheDeclaredWords) {
  std::mt19937_64 rng(20261222);
  std::uniform_real_distribution<double> exponent(-9.0, -3.0);
  std::size_t checked = 0;
  for (const Key<ScenarioFile>& key : ScenarioFile::keys()) {
    const bool numeric = key.kind == KeyKind::real || key.kind == KeyKind::angle || key.kind == KeyKind::integer ||
                         key.kind == KeyKind::optional_real;
    if (!numeric) continue;
    const Range& range = key.range;
    ASSERT_TRUE(std::isfinite(range.min) && std::isfinite(range.max)) << key.name;
    std::vector<double> outside;
    for (int draw = 0; draw < 3; ++draw) {
      const double step = std::pow(10.0, exponent(rng));
      if (key.kind == KeyKind::integer) {
        outside = {range.min - 1.0, range.max + 1.0};
        break;
      }
      outside.push_back(range.min == 0.0 ? -step : range.min - std::abs(range.min) * step);
      outside.push_back(range.max == 0.0 ? step : range.max + std::abs(range.max) * step);
    }
    if (range.max_open) outside.push_back(range.max);
    for (const double value : outside) {
      const std::string text =
          key.kind == KeyKind::integer ? std::to_string(static_cast<long long>(value)) : shortest(value);
      const std::string words = promised_refusal(range, value, key.unit);
      const Refusal refusal = refuse(nested(key.name, text));
      EXPECT_TRUE(refusal.refused) << key.name << " = " << text;
      EXPECT_EQ(refusal.what,
                std::string(kSource) + ":" + std::to_string(nested_line(key.name)) + ": " + key.name + ": " + words);
      ScenarioFile scenario;
      if (key.kind == KeyKind::real) key.real(scenario) = value;
      if (key.kind == KeyKind::angle) key.real(scenario) = deg_to_rad(value);
      if (key.kind == KeyKind::integer) key.integer(scenario) = static_cast<int>(value);
      if (key.kind == KeyKind::optional_real) key.optional(scenario) = value;
      try {
        scenario.validate();
        ADD_FAILURE() << key.name << " = " << text << " passes validate()";
      } catch (const ParameterError& error) {
        EXPECT_EQ(error.field(), key.name);
        // An angle is checked in rad: its degrees come back from the conversion within a rounding.
        if (key.kind != KeyKind::angle) {
          EXPECT_EQ(std::string(error.what()), key.name + ": " + words);
        }
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 300U);
}

TEST(ScenarioKeys, AListOneItemLongerThanItsDeclaredLimitIsRefused) {
  for (const Key<ScenarioFile>& key : ScenarioFile::keys()) {
    if (key.kind != KeyKind::list) continue;
    std::string items = "[";
    for (std::size_t i = 0; i <= key.max_items; ++i) items += i == 0 ? "0" : ", 0";
    const Refusal refusal = refuse(nested(key.name, items + "]"));
    EXPECT_EQ(refusal.what, std::string(kSource) + ":" + std::to_string(nested_line(key.name)) + ": " + key.name +
                                ": " + std::to_string(key.max_items + 1) + " items given, at most " +
                                std::to_string(key.max_items) + " are allowed");
  }
}

// docs/scenario-keys.md's table is the output of `formation scenario --markdown` (scenario_keys_markdown()).
TEST(ScenarioFile, TheKeyTablePageIsTheGeneratedOne) {
  const std::filesystem::path page = std::filesystem::path(FORMATION_SOURCE_DIR) / "docs" / "scenario-keys.md";
  std::ifstream in(page);
  ASSERT_TRUE(in) << page;
  std::string table;
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("| key | default | unit |", 0) == 0) inside = true;
    if (!inside) continue;
    if (line.empty()) break;
    table += line + "\n";
  }
  EXPECT_EQ(table, scenario_keys_markdown()) << "regenerate it: scripts/update_scenario_keys.sh";
  EXPECT_NE(scenario_keys_markdown().find("| `leader.max_speed` | `1.0` | m/s | [0.001, 100] | "), std::string::npos);
}

}  // namespace
}  // namespace formation::io
