// Runs that try hard to make robots collide, with UWB noise and the motors' mismatch on: the safety
// filter must keep every pair apart (true positions), and without it the same runs do collide, so that
// each test is one the filter could fail.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <utility>

#include "formation/io/scenario_file.hpp"
#include "formation/core/parameters.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/run_observer.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/simulator.hpp"

namespace formation {
namespace {

// The run's summary and, at its last step, the largest distance of a robot from its planned place.
struct Outcome {
  RunSummary summary;
  double final_error_m{0.0};
};

class Watch : public RunObserver {
 public:
  Watch(const Scenario& scenario, const Plan& plan) : metrics(scenario, plan) {}
  void on_fix(std::size_t robot, const FixSample& fix) override { metrics.on_fix(robot, fix); }
  void on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) override {
    metrics.on_step(k, t, robots);
    final_error = 0.0;
    for (const RobotSample& r : robots)
      final_error = std::max(final_error, std::hypot(r.truth.x - r.reference.x, r.truth.y - r.reference.y));
  }
  RunMetrics metrics;
  double final_error{0.0};
};

// One thread: the large runs below cost a core's time, not a busy machine's spinning threads (the outputs are
// the same whatever the number of threads).
Outcome run_watched(Scenario scenario, bool safety) {
  scenario.safety.enabled = safety;
  const Plan plan = plan_scenario(scenario);
  Watch watch(scenario, plan);
  simulate(scenario, plan, watch, {}, 1);
  return {watch.metrics.summary(), watch.final_error};
}

RunSummary run(Scenario scenario, bool safety) { return run_watched(std::move(scenario), safety).summary; }

// A tight triangle (side 1.2 m, robots 0.6 m wide) on a short straight path.
Scenario tight_triangle() {
  return io::parse_scenario(R"(
leader:
  goal: {x: 12.0, y: 0.0, heading_deg: 0.0}
formation:
  side: 1.2
robot:
  min_separation: 1.0
sim:
  settle_time: 15.0
)",
                            "tight.yaml");
}

// A push lands a robot where nothing touches it (a push is a displacement: one into contact could not be
// prevented), but on the far side of a neighbour, so that its way back to its place goes through it.
TEST(SafetyRuns, AFollowerPushedPastItsNeighbourDoesNotHitItOnItsWayBack) {
  // left and right are 1.2 m apart across the leader's track; right lands 1.0 to 1.4 m beyond left.
  for (const double dx : {-0.3, 0.0, 0.3}) {
    for (const double dy : {2.2, 2.4, 2.6}) {
      Scenario s = tight_triangle();
      s.faults.pushes.push_back({"right", 4.0, {dx, dy}});
      const Outcome with = run_watched(s, true);
      EXPECT_EQ(with.summary.collisions.count, 0U) << "push (" << dx << ", " << dy << ")";
      EXPECT_GT(with.summary.safety.interventions, 0U);
      // Reported only when two came within robot.min_separation.
      EXPECT_GE(with.summary.safety.min_distance_m.value_or(s.robot.min_separation), 2.0 * s.robot.radius);
      // Its place is beyond left, which holds its own: the two may hold each other, and the deadlock rule
      // frees them. Without the rule's approach to the place they ended swapped, 1.1 to 1.4 m from their
      // places; what remains is the lateral error Kanayama's law leaves once the formation has stopped
      // (measured: at most 0.73 m over these pushes).
      for (const Deadlock& d : with.summary.safety.deadlocks) EXPECT_GE(d.end_s - d.start_s, s.safety.deadlock_time);
      EXPECT_LT(with.final_error_m, 0.8) << "push (" << dx << ", " << dy << ")";
    }
  }
  Scenario s = tight_triangle();
  s.faults.pushes.push_back({"right", 4.0, {0.0, 2.4}});
  EXPECT_GT(run(s, false).collisions.count, 0U) << "without the filter the way back goes through left";
}

TEST(SafetyRuns, AFollowerPushedAheadInAColumnDoesNotHitTheOneItPassed) {
  const Scenario base = io::parse_scenario(R"(
leader:
  goal: {x: 20.0, y: 0.0, heading_deg: 0.0}
formation:
  shape: column
  count: 4
  spacing: 1.6
sim:
  settle_time: 4.0
)",
                                           "column.yaml");
  // f2 lands halfway between the leader and f1, 0.8 m from each.
  Scenario s = base;
  s.faults.pushes.push_back({"f2", 5.0, {2.4, 0.0}});
  const RunSummary with = run(s, true);
  EXPECT_EQ(with.collisions.count, 0U);
  EXPECT_GT(with.safety.interventions, 0U);
  EXPECT_GT(run(s, false).collisions.count, 0U) << "without the filter f2 backs into f1";
}

TEST(SafetyRuns, SeededRandomPushesInAGridCauseNoContact) {
  Scenario s = io::parse_scenario(R"(
leader:
  goal: {x: 15.0, y: 0.0, heading_deg: 0.0}
formation:
  shape: grid
  count: 35
  columns: 6
  spacing: 1.6
sim:
  settle_time: 3.0
)",
                                  "grid.yaml");
  const Plan plan = plan_scenario(s);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> push(-2.0, 2.0);
  std::uniform_real_distribution<double> when(2.0, 8.0);
  // Pushes that land at least 0.9 m from every robot's planned place at that time.
  for (int k = 1; k <= 35 && s.faults.pushes.size() < 12; ++k) {
    const double t = when(rng);
    const std::size_t robot = *plan.index_of("f" + std::to_string(k));
    const ReferenceState from = reference_at(plan, robot, t);
    const Eigen::Vector2d d(push(rng), push(rng));
    bool clear = true;
    for (std::size_t j = 0; j < plan.robots.size(); ++j) {
      const ReferenceState other = reference_at(plan, j, t);
      clear = clear && (j == robot || std::hypot(from.x + d.x() - other.x, from.y + d.y() - other.y) >= 0.9);
    }
    if (clear) s.faults.pushes.push_back({plan.robots[robot].name, t, d});
  }
  ASSERT_GE(s.faults.pushes.size(), 8U);
  const RunSummary with = run(s, true);
  EXPECT_EQ(with.collisions.count, 0U);
  EXPECT_GT(with.safety.interventions, 0U);
}

// A grid of 1,000 robots, 32 abreast and 1.6 m apart, on `path` for 5 s.
Scenario thousand_robot_grid(const std::string& leader) {
  return io::parse_scenario("leader:\n" + leader + R"(
formation:
  shape: grid
  count: 999
  columns: 32
  spacing: 1.6
sim:
  duration: 5.0
)",
                            "grid.yaml");
}

// 40 seeded random pushes of up to 2 m per axis, each landing at least 0.9 m from every planned place: on a
// straight path every robot is within centimetres of its place, so none lands in contact.
TEST(SafetyRuns, SeededRandomPushesInAThousandRobotGridCauseNoContact) {
  Scenario s = thousand_robot_grid("  start: {x: 0, y: 0, heading_deg: 0}\n  goal: {x: 15, y: 0, heading_deg: 0}\n");
  const Plan plan = plan_scenario(s);
  ASSERT_EQ(plan.robots.size(), 1000U);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> push(-2.0, 2.0);
  std::uniform_real_distribution<double> when(0.5, 3.0);
  for (int k = 1; k <= 999 && s.faults.pushes.size() < 40; ++k) {
    const double t = when(rng);
    const std::size_t robot = *plan.index_of("f" + std::to_string(k * 7 % 999 + 1));
    const ReferenceState from = reference_at(plan, robot, t);
    const Eigen::Vector2d d(push(rng), push(rng));
    bool clear = true;
    for (std::size_t j = 0; j < plan.robots.size() && clear; ++j) {
      const ReferenceState other = reference_at(plan, j, t);
      clear = j == robot || std::hypot(from.x + d.x() - other.x, from.y + d.y() - other.y) >= 0.9;
    }
    if (clear) s.faults.pushes.push_back({plan.robots[robot].name, t, d});
  }
  ASSERT_EQ(s.faults.pushes.size(), 40U);
  const Outcome with = run_watched(s, true);
  EXPECT_EQ(with.summary.collisions.count, 0U);
  EXPECT_GT(with.summary.safety.interventions, 0U);
  EXPECT_GE(with.summary.safety.min_distance_m.value_or(s.robot.min_separation), 2.0 * s.robot.radius);
  // The last pushed robots are still on their way back at 5 s.
  EXPECT_LT(with.final_error_m, 1.5);
  EXPECT_LT(with.summary.formation_rms_error_m, 0.15);
}

// A formation that reshapes to pass a corridor narrower than itself (examples/corridor.yaml: the triangle
// becomes a column before the walls and the triangle again after them): the robots keep apart from each
// other and from the walls while their places move, and end on their places.
TEST(SafetyRuns, AFormationThatReshapesThroughACorridorKeepsApartAndOffTheWalls) {
  Scenario s = io::load_scenario(std::string(FORMATION_SOURCE_DIR) + "/examples/corridor.yaml");
  s.sim.settle_time = 5.0;
  const Outcome with = run_watched(s, true);
  EXPECT_EQ(with.summary.collisions.count, 0U);
  ASSERT_TRUE(with.summary.obstacles.has_value());
  EXPECT_EQ(with.summary.obstacles->collisions.count, 0U) << "no robot touched a wall";
  EXPECT_GT(with.summary.obstacles->clearance_m, 0.0) << with.summary.obstacles->robot << " nearest " << with.summary.obstacles->to;
  EXPECT_LT(with.final_error_m, 0.5) << "every robot back at its place in the triangle";
  EXPECT_LT(with.summary.formation_rms_error_m, 0.3);
}

// The same grid on an S-bend that its outer robots cannot drive (the planner refuses it: they would need
// wheels of up to 5.9 m/s and to reverse): they saturate, metres off their places, and the filters act on
// commands that flip at the wheel limits. Broadcasting each robot's command instead of its encoders' speeds,
// a neighbour told to stop was taken as stopped while its wheels still carried it on at up to 1.8 m/s:
// f31 and f63 came within 0.50 m.
TEST(SafetyRuns, AThousandRobotGridAtItsWheelLimitsKeepsApart) {
  const Scenario s = thousand_robot_grid("  goal: {x: 15, y: 0, heading_deg: 0}\n");
  const Outcome with = run_watched(s, true);
  EXPECT_EQ(with.summary.collisions.count, 0U);
  EXPECT_GT(with.summary.safety.blocked, 0U) << "boxed-in robots braked";
}

// A column of `count` robots 1.2 m apart behind a leader that drives 12 m at up to 1.5 m/s and stops at
// 3 m/s² (wheels that can brake so), then `settle_time` s more.
Scenario braking_column(int count, double settle_time) {
  Scenario s;
  s.leader.goal = {12.0, 0.0, 0.0};
  s.leader.max_speed = 1.5;
  s.leader.max_accel = 3.0;
  s.formation.shape = FormationShape::column;
  s.formation.count = count;
  s.formation.spacing = 1.2;
  s.robot.max_wheel_accel = 4.0;
  s.sim.settle_time = settle_time;
  s.validate();
  return s;
}

// The leader stops from 1.5 m/s at 3 m/s² (wheels that can brake so) with its column 1.2 m apart, a few σ beyond the distance the
// filters keep between the controlled points (2·radius + margin + 2·lookahead = 0.95 m, plus 2σ of each
// estimate): the followers, which lag their references, must not run into the robot ahead.
TEST(SafetyRuns, ALeaderThatBrakesHardInATightColumnIsNotRunInto) {
  const Scenario s = braking_column(5, 8.0);
  const Outcome with = run_watched(s, true);
  EXPECT_EQ(with.summary.collisions.count, 0U);
  EXPECT_GT(with.summary.safety.interventions, 0U) << "the filter held a follower back";
  EXPECT_GE(with.summary.safety.min_distance_m.value_or(s.robot.min_separation), 2.0 * s.robot.radius);
  EXPECT_LT(with.final_error_m, 0.3) << "every robot back at its place once the column has stopped";
}

// The braking column's leader falls silent as it begins to brake: f1 hears no leader state, waits
// control.leader_timeout and brakes at control.max_decel (0.5 m/s², 4.5 m from 1.5 m/s), far more than the
// 1.2 m to the stopped leader, which its filter holds, stopped, for safety.silent_time; f2 and f3 follow f1.
TEST(SafetyRuns, FollowersWhoseLeaderFallsSilentKeepClearOfItAndOfEachOther) {
  Scenario s = braking_column(3, 6.0);
  const Plan plan = plan_scenario(s);
  double braking = 0.0;
  while (reference_at(plan, 0, braking).accel >= 0.0) braking += s.sim.dt;
  s.faults.silences.push_back({"leader", braking});
  TraceRecorder trace({"leader", "f1", "f2", "f3"});
  RunMetrics metrics(s, plan);
  ObserverList both({&trace, &metrics});
  simulate(s, plan, both, {}, 1);
  const RunSummary with = metrics.summary();
  EXPECT_EQ(with.collisions.count, 0U);
  EXPECT_GT(with.safety.interventions, 0U);
  EXPECT_GE(with.safety.min_distance_m.value_or(s.robot.min_separation), 2.0 * s.robot.radius);
  const SimResult& result = trace.result();
  const RobotTrace& f1 = result.robots[1];
  const auto lost = std::find(f1.status.begin(), f1.status.end(), AgentStatus::parent_lost);
  ASSERT_NE(lost, f1.status.end()) << "f1 brakes for its lost leader";
  const double lost_at = result.times[static_cast<std::size_t>(lost - f1.status.begin())];
  // Its leader's last state was sent at the last ranging step before the silence.
  EXPECT_GT(lost_at, braking - 1.0 / s.uwb.rate + s.control.parent_timeout);
  EXPECT_LE(lost_at, braking + s.control.parent_timeout + s.sim.dt);
  // The leader holds its goal, f1 stops short of it and stays stopped, the others behind f1.
  EXPECT_EQ(f1.status.back(), AgentStatus::parent_lost);
  EXPECT_LT(std::abs(f1.v.back()), 0.01);
  for (std::size_t i = 1; i < result.robots.size(); ++i)
    EXPECT_LT(result.robots[i].truth.back().x, result.robots[i - 1].truth.back().x);
  EXPECT_GT(run(s, false).collisions.count, 0U) << "without the filter f1 brakes into the stopped leader";
}

// A silence is a fault of the run: at a time before its end.
TEST(SafetyRuns, ASilenceAfterTheRunIsRefused) {
  Scenario s;
  s.faults.silences.push_back({"left", 1e5});
  const Plan plan = plan_scenario(s);
  TraceRecorder trace({"leader", "left", "right"});
  try {
    simulate(s, plan, trace);
    FAIL() << "expected a refusal";
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), "faults.silences[0].time");
    EXPECT_NE(std::string(error.what()).find("is not before the run's end"), std::string::npos) << error.what();
  }
}

// A wedge whose neighbours are 1.1 m apart, just beyond the distance the filters keep, through a turn: the
// filter acts whenever the UWB noise brings two estimates close, and must leave the formation in place.
TEST(SafetyRuns, AWedgeJustAboveTheSafetyDistanceKeepsItsShape) {
  const Scenario s = io::parse_scenario(R"(
leader:
  start: {x: 0.0, y: 0.0, heading_deg: 0.0}
  goal: {x: 16.0, y: 6.0, heading_deg: 40.0}
formation:
  shape: wedge
  count: 6
  spacing: 1.1
sim:
  settle_time: 6.0
)",
                                        "wedge.yaml");
  const Outcome with = run_watched(s, true);
  EXPECT_EQ(with.summary.collisions.count, 0U);
  EXPECT_GE(with.summary.safety.min_distance_m.value_or(s.robot.min_separation), 2.0 * s.robot.radius);
  EXPECT_GT(with.summary.safety.interventions, 0U);
  EXPECT_LT(with.final_error_m, 0.3);
  EXPECT_LT(with.summary.formation_rms_error_m, 0.1);
}

// A plan that clips a rock (planned anyway, as --allow-infeasible does): the filter keeps every robot off it.
TEST(SafetyRuns, ARockOnThePlannedPathIsNotHit) {
  const Scenario s = io::parse_scenario(R"(
leader:
  goal: {x: 20.0, y: 0.0, heading_deg: 0.0}
formation:
  side: 3.0
obstacles:
  - {circle: {x: 10.0, y: 0.0, radius: 0.5}, name: rock}
sim:
  settle_time: 5.0
)",
                                        "rock.yaml");
  const RunSummary with = run(s, true);
  ASSERT_TRUE(with.obstacles.has_value());
  EXPECT_EQ(with.obstacles->collisions.count, 0U);
  EXPECT_GT(with.safety.interventions, 0U);
  const RunSummary without = run(s, false);
  ASSERT_TRUE(without.obstacles.has_value());
  EXPECT_GT(without.obstacles->collisions.count, 0U) << "without the filter the leader drives over the rock";
}

TEST(SafetyRuns, TheShippedScenariosAreNotTouched) {
  const RunSummary summary = run(Scenario{}, true);
  EXPECT_EQ(summary.safety.interventions, 0U);
  EXPECT_TRUE(summary.safety.enabled);
  EXPECT_FALSE(summary.safety.min_distance_m.has_value());
}

}  // namespace
}  // namespace formation
