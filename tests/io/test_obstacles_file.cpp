// The scenario file's obstacles and arena: read as written, printed back the same, refused at the line of
// the offending key; plan.json's clearances and summary.json's obstacle keys appear only when the scenario
// has obstacles or an arena.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "formation/io/plan_output.hpp"
#include "formation/io/run_output.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/simulator.hpp"
#include "support/expect_scenario_error.hpp"

namespace formation {
namespace {

using test_support::expect_scenario_error;

constexpr const char* kField =
    "obstacles:\n"
    "  - {circle: {x: 50.0, y: 10.0, radius: 2.0}, name: rock}\n"
    "  - polygon: [[20.0, 20.0], [30.0, 20.0], [30.0, 30.0], [25.0, 24.0], [20.0, 30.0]]\n"
    "arena: {min: [-20.0, -70.0], max: [120.0, 60.0]}\n";

TEST(ObstacleFile, ObstaclesAndTheArenaAreReadAndPrintedBack) {
  const Scenario s = io::parse_scenario(kField, "field.yaml");
  ASSERT_EQ(s.obstacles.obstacles.size(), 2U);
  EXPECT_EQ(s.obstacles.obstacles[0].name, "rock");
  EXPECT_EQ(s.obstacles.obstacles[0].shape, ObstacleShape::circle);
  EXPECT_EQ(s.obstacles.obstacles[0].center, Eigen::Vector2d(50.0, 10.0));
  EXPECT_EQ(s.obstacles.obstacles[0].radius, 2.0);
  EXPECT_EQ(s.obstacles.obstacles[1].name, "");
  ASSERT_EQ(s.obstacles.obstacles[1].vertices.size(), 5U);
  EXPECT_EQ(s.obstacles.obstacles[1].vertices[3], Eigen::Vector2d(25.0, 24.0));
  ASSERT_TRUE(s.obstacles.arena().has_value());
  EXPECT_EQ(s.obstacles.arena()->min, Eigen::Vector2d(-20.0, -70.0));
  const nlohmann::json json = io::scenario_to_json(s);
  EXPECT_EQ(json["obstacles"][0]["circle"]["radius"], 2.0);
  EXPECT_EQ(json["obstacles"][0]["name"], "rock");
  EXPECT_EQ(json["obstacles"][1]["polygon"][4][1], 30.0);
  EXPECT_EQ(json["arena"]["max"][1], 60.0);
  // The default: the open plane, printed as an empty list and null corners.
  const nlohmann::json open = io::scenario_to_json(Scenario{});
  EXPECT_EQ(open["obstacles"], nlohmann::json::array());
  EXPECT_TRUE(open["arena"]["min"].is_null());
  EXPECT_TRUE(Scenario{}.obstacles.empty());
  // The dict a Python user passes is the JSON of the same scenario: it reads back to the same obstacles.
  const Scenario again = io::parse_scenario(json.dump(), "again.json");
  EXPECT_EQ(io::scenario_to_json(again), json);
}

TEST(ObstacleFile, EveryMistakeIsRefusedAtItsLine) {
  const std::string src = "bad.yaml";
  expect_scenario_error("obstacles: 3\n", src, 1, "obstacles", {"expected a list"});
  expect_scenario_error("obstacles:\n  - {square: 1}\n", src, 2, "obstacles[0].square", {"unknown key"});
  expect_scenario_error("obstacles:\n  - {name: a}\n", src, 2, "obstacles[0]",
                        {"every obstacle needs a circle: {x, y, radius} or a polygon: [[x, y], ...]"});
  expect_scenario_error("obstacles:\n  - {circle: {x: 1, y: 2, radius: 1}, polygon: [[0, 0], [1, 0], [0, 1]]}\n", src,
                        2, "obstacles[0]", {"a circle or a polygon, not both"});
  expect_scenario_error("obstacles:\n  - {circle: {x: 1, y: 2}}\n", src, 2, "obstacles[0].circle",
                        {"a circle needs x, y and radius"});
  expect_scenario_error("obstacles:\n  - {circle: {x: 1, y: 2, radius: -1}}\n", src, 2, "obstacles[0].circle.radius",
                        {"-1 must be greater than 0"});
  expect_scenario_error("obstacles:\n  - {circle: {x: 1, y: 2, r: 1}}\n", src, 2, "obstacles[0].circle.r",
                        {"unknown key"});
  expect_scenario_error("obstacles:\n  - {polygon: [[0, 0], [1, 0]]}\n", src, 2, "obstacles[0].polygon",
                        {"2 vertices given, a polygon needs at least 3"});
  expect_scenario_error("obstacles:\n  - {polygon: [[0, 0], [1], [0, 1]]}\n", src, 2, "obstacles[0].polygon[1]",
                        {"expected [x, y] in m"});
  expect_scenario_error("obstacles:\n  - {polygon: [[0, 0], [1, 0], [0, 2e6]]}\n", src, 2, "obstacles[0].polygon[2][1]",
                        {"2000000 m must be at most 1e6 m"});
  expect_scenario_error("obstacles:\n  - {polygon: 5}\n", src, 2, "obstacles[0].polygon",
                        {"expected a list of [x, y]"});
  expect_scenario_error(
      "obstacles:\n  - {circle: {x: 0, y: 0, radius: 1}}\n  - polygon:\n"
      "      [[0, 0], [2, 2], [2, 0], [0, 2]]\n",
      src, 3, "obstacles[1].polygon",
      {"edges 0 ([0, 0] to [2, 2]) and 2 ([2, 0] to [0, 2]) meet: a polygon must not intersect itself"});
  expect_scenario_error("obstacles:\n  - {circle: {x: 0, y: 0, radius: 1}, name: \"a b\"}\n", src, 2,
                        "obstacles[0].name", {"is not a name"});
  expect_scenario_error(
      "obstacles:\n  - {circle: {x: 0, y: 0, radius: 1}, name: a}\n"
      "  - {circle: {x: 5, y: 0, radius: 1}, name: a}\n",
      src, 3, "obstacles[1].name", {"a is also the name of obstacles[0]"});
  expect_scenario_error("arena: {min: [0, 0]}\n", src, 1, "arena.max",
                        {"arena.min is given, so this corner is needed too"});
  expect_scenario_error("arena: {min: [0, 0], max: [10]}\n", src, 1, "arena.max", {"expected [x, y] in m, or null"});
  expect_scenario_error("arena:\n  min: [0, 20]\n  max: [10, 10]\n", src, 2, "arena.min[1]",
                        {"20 must be less than arena.max[1] (10)"});
  expect_scenario_error("arena: {min: [0, 0], max: [10, 10], mid: 3}\n", src, 1, "arena.mid", {"unknown key"});
  expect_scenario_error("robot: {clearance: -0.1}\n", src, 1, "robot.clearance", {"-0.1 must be at least 0"});
}

TEST(ObstacleFile, PlanAndSummaryReportClearancesOnlyWithObstacles) {
  Scenario open;
  open.sim.dt = 0.05;
  const Plan plain = plan_scenario(open);
  const nlohmann::json plain_json = io::plan_to_json(plain);
  for (const auto& robot : plain_json["robots"]) EXPECT_FALSE(robot.contains("clearance"));

  Scenario field = io::parse_scenario(kField, "field.yaml");
  field.sim.dt = 0.05;
  field.robot.clearance = 0.5;
  const Plan plan = plan_scenario(field);
  const nlohmann::json json = io::plan_to_json(plan);
  ASSERT_TRUE(json["robots"][0].contains("clearance"));
  for (std::size_t r = 0; r < plan.robots.size(); ++r) {
    const nlohmann::json& c = json["robots"][r]["clearance"];
    const RobotClearance& expected = *plan.robots[r].clearance;
    EXPECT_EQ(c["distance_m"], expected.least.distance_m);
    EXPECT_EQ(c["clearance_m"], expected.least.distance_m - field.robot.radius);
    EXPECT_EQ(c["time_s"], expected.least.time_s);
    EXPECT_EQ(c["to"], expected.least.to);
    EXPECT_EQ(c["required_m"], 0.5);
    EXPECT_EQ(c.contains("first_breach"), expected.breach.has_value());
  }

  // A short run: the summary gains the obstacle keys, and its least clearance is that of the true positions.
  field.sim.duration = 20.0;
  const SimResult result = simulate(field, plan);
  const RunSummary summary = summarize(field, plan, result);
  ASSERT_TRUE(summary.obstacles.has_value());
  double least = INFINITY;
  for (const RobotTrace& robot : result.robots) {
    for (const Pose2& truth : robot.truth)
      least = std::min(least, plan.obstacles->nearest({truth.x, truth.y}).distance);
  }
  EXPECT_EQ(summary.obstacles->distance_m, least);
  EXPECT_EQ(summary.obstacles->collisions.count, 0U);
  const nlohmann::json s = io::summary_to_json(summary);
  EXPECT_EQ(s["obstacle_collisions"]["count"], 0);
  EXPECT_EQ(s["obstacle_clearance"]["distance_m"], least);
  EXPECT_FALSE(io::summary_to_json(summarize(open, plain, simulate(open, plain))).contains("obstacle_collisions"));
}

// The example of a refusal: the left follower's way crosses the rock "stray"; the refusal names it.
TEST(ObstacleFile, TheRefusedExampleIsRefusedNamingTheRobotAndTheRock) {
  const std::filesystem::path file =
      std::filesystem::path(FORMATION_SOURCE_DIR) / "examples" / "refused" / "obstacle_field.yaml";
  const Plan plan = plan_scenario(io::load_scenario(file));
  const std::vector<std::string> refusals = plan.refusals();
  ASSERT_EQ(refusals.size(), 1U);
  EXPECT_EQ(refusals[0].rfind("left: comes within ", 0), 0U) << refusals[0];
  EXPECT_NE(refusals[0].find(" m of stray at t = "), std::string::npos) << refusals[0];
  EXPECT_NE(refusals[0].find("closer than robot.radius + robot.clearance = 0.8 m (nearest: enters stray by "),
            std::string::npos)
      << refusals[0];
  EXPECT_THROW(require_drivable(plan, false), std::runtime_error);
  // plan.json: the robot that hits the rock is not feasible, nor is the plan; the others are.
  const nlohmann::json json = io::plan_to_json(plan);
  EXPECT_FALSE(json["feasible"]);
  EXPECT_EQ(json["robots"][1]["name"], "left");
  EXPECT_FALSE(json["robots"][1]["feasible"]);
  EXPECT_TRUE(json["robots"][0]["feasible"]);
  EXPECT_EQ(json["robots"][1]["clearance"]["first_breach"]["to"], "stray");
}

// The examples of leader.path: auto: the default triangle finds its way across the field, every robot clear
// and within its wheel limits; the wall whose only gap is too narrow is refused with the gap's width.
TEST(ObstacleFile, TheAutoExamplesPlanOrAreRefusedWithTheirReason) {
  const std::filesystem::path examples =
      std::filesystem::path(FORMATION_SOURCE_DIR) / "examples";
  Scenario field = io::load_scenario(examples / "obstacle_field_auto.yaml");
  field.sim.dt = 0.05;
  const Plan plan = plan_scenario(field);
  EXPECT_TRUE(plan.is_drivable()) << (plan.refusals().empty() ? "" : plan.refusals()[0]);
  EXPECT_GT(plan.path().segment_count(), 3U);
  for (const RobotPlan& robot : plan.robots) EXPECT_GE(robot.clearance->least.clearance_m, field.robot.clearance);
  try {
    static_cast<void>(plan_scenario(io::load_scenario(examples / "refused" / "no_route.yaml")));
    ADD_FAILURE() << "no_route.yaml was planned";
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), "leader.path");
    EXPECT_NE(std::string(error.what()).find("it needs passages 22.68 m wide; the narrowest passage of the widest way "
                                             "is 12 m, between wall_south and wall_north"),
              std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace formation
