// The formation's transitions in scenario files: read and printed back, refused at the line of the
// offending key; and examples/corridor.yaml, whose triangle passes a corridor narrower than itself by
// reshape: auto, planned clear of both walls and run without an obstacle collision (true positions).

#include <gtest/gtest.h>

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

namespace fs = std::filesystem;
using test_support::expect_scenario_error;

const fs::path kExamples = fs::path(FORMATION_SOURCE_DIR) / "examples";

TEST(ReshapeFile, TransitionsAreReadAndPrintedBack) {
  const Scenario s = io::parse_scenario(
      "formation:\n"
      "  transitions:\n"
      "    - {at_s: 30.0, shape: column}\n"
      "    - {at_waypoint: 1, shape: [[-5.0, 2.0], [-5.0, -2.0]]}\n"
      "    - {at_s: 90.0, shape: formation}\n"
      "  transition_time: 8.0\n"
      "  narrow: line\n",
      "t.yaml");
  ASSERT_EQ(s.formation.transitions.size(), 3U);
  EXPECT_EQ(*s.formation.transitions[0].at_s, 30.0);
  EXPECT_EQ(s.formation.transitions[0].shape.kind, ShapeSpec::Kind::column);
  EXPECT_EQ(*s.formation.transitions[1].at_waypoint, 1U);
  ASSERT_EQ(s.formation.transitions[1].shape.places.size(), 2U);
  EXPECT_EQ(s.formation.transitions[1].shape.places[1], Eigen::Vector2d(-5.0, -2.0));
  EXPECT_EQ(s.formation.transitions[2].shape.kind, ShapeSpec::Kind::formation);
  EXPECT_EQ(s.formation.transition_time, 8.0);
  EXPECT_EQ(s.formation.narrow.kind, ShapeSpec::Kind::line);
  const nlohmann::json json = io::scenario_to_json(s);
  EXPECT_EQ(json["formation"]["transitions"][0]["shape"], "column");
  EXPECT_EQ(json["formation"]["transitions"][1]["shape"][0][1], 2.0);
  EXPECT_EQ(io::scenario_to_json(io::parse_scenario(json.dump(), "again.json")), json);
  const nlohmann::json defaults = io::scenario_to_json(Scenario{});
  EXPECT_EQ(defaults["formation"]["transitions"], nlohmann::json::array());
  EXPECT_EQ(defaults["formation"]["narrow"], "column");
  EXPECT_EQ(defaults["formation"]["reshape"], "off");
}

TEST(ReshapeFile, EveryMistakeIsRefusedAtItsLine) {
  const std::string src = "bad.yaml";
  expect_scenario_error("formation:\n  transitions:\n    - {shape: column}\n", src, 3, "formation.transitions[0]",
                        {"needs at_s", "or at_waypoint"});
  expect_scenario_error("formation:\n  transitions:\n    - {at_s: 3, at_waypoint: 1, shape: line}\n", src, 3,
                        "formation.transitions[0]", {"not both"});
  expect_scenario_error("formation:\n  transitions:\n    - {at_s: 3}\n", src, 3, "formation.transitions[0].shape",
                        {"needs a shape"});
  expect_scenario_error("formation:\n  transitions:\n    - {at_s: 3, shape: zigzag}\n", src, 3,
                        "formation.transitions[0].shape", {"\"zigzag\" is not a shape"});
  expect_scenario_error("formation:\n  transitions:\n    - {at_s: -3, shape: line}\n", src, 3,
                        "formation.transitions[0].at_s", {"-3", "at least 0"});
  expect_scenario_error("formation:\n  transitions:\n    - {at_s: 3, shape: [[1, 2, 3]]}\n", src, 3,
                        "formation.transitions[0].shape[0]", {"expected [x, y] in m"});
  expect_scenario_error("formation:\n  narrow: formation\n", src, 2, "formation.narrow", {"is not a shape"});
  expect_scenario_error("formation:\n  transition_time: 0\n", src, 2, "formation.transition_time",
                        {"must be greater than 0"});
  expect_scenario_error("formation:\n  reshape: sometimes\n", src, 2, "formation.reshape", {"off", "auto"});
  expect_scenario_error("control:\n  mode: open_loop\nformation:\n  reshape: auto\n", src, 2, "control.mode",
                        {"keeps every offset fixed", "closed_loop"});
}

TEST(ReshapeFile, TheCorridorIsPassedInAColumnWithoutTouchingAWall) {
  const Scenario scenario = io::load_scenario(kExamples / "corridor.yaml");
  const Plan plan = plan_scenario(scenario);
  EXPECT_TRUE(plan.is_drivable()) << plan.refusals().front();
  ASSERT_EQ(plan.transitions.size(), 2U);
  EXPECT_EQ(plan.transitions[0].shape, "column");
  EXPECT_EQ(plan.transitions[1].shape, "formation");
  const nlohmann::json json = io::plan_to_json(plan);
  EXPECT_EQ(json["transitions"][0]["start_s"], plan.transitions[0].start_s);
  EXPECT_FALSE(io::plan_to_json(plan_scenario(Scenario{})).contains("transitions"));
  // Without reshaping the triangle's followers would run into the walls.
  Scenario rigid = scenario;
  rigid.formation.reshape = ReshapeMode::off;
  EXPECT_FALSE(plan_scenario(rigid).is_drivable());

  const SimResult result = simulate(scenario, plan);
  const RunSummary summary = summarize(scenario, plan, result);
  ASSERT_TRUE(summary.obstacles.has_value());
  EXPECT_EQ(summary.obstacles->collisions.count, 0U);
  double least = INFINITY;
  for (const RobotTrace& robot : result.robots) {
    for (const Pose2& truth : robot.truth) least = std::min(least, plan.obstacles->nearest({truth.x, truth.y}).distance);
  }
  EXPECT_GT(least, scenario.robot.radius);
}

}  // namespace
}  // namespace formation
