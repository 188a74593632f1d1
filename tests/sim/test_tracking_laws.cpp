// The tracking laws in closed loop (control.law): each keeps every robot of a short default scenario on its
// reference and its formation, recovers from a push, and is deterministic; the pursuit laws' look-ahead
// points are on the robot's reference path ahead of it, in robots.csv and the report only when they run.

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/io/run_output.hpp"
#include "formation/planning/plan.hpp"
#include "formation/report/report_data.hpp"
#include "formation/report/run_session.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/simulator.hpp"

namespace formation {
namespace {

constexpr TrackingLaw kLaws[] = {TrackingLaw::kanayama, TrackingLaw::pure_pursuit, TrackingLaw::regulated_pure_pursuit};

// The paper's headings over a third of its way (about 75 s), a follower pushed 1 m sideways at 30 s.
Scenario short_run(TrackingLaw law) {
  Scenario s;
  s.leader.goal = {40.0, 10.0, deg_to_rad(30.0)};
  s.control.law = law;
  s.faults.pushes.push_back({"left", 30.0, Eigen::Vector2d(0.0, 1.0)});
  return s;
}

// The first 3 s of short_run, without its push: enough to see which columns and series a law adds.
Scenario first_seconds(TrackingLaw law) {
  Scenario s = short_run(law);
  s.sim.duration = 3.0;
  s.faults.pushes.clear();
  return s;
}

// Bounds of a few times Kanayama's figures: the pursuit laws cut the corners of the short path's turns
// (their known cross-track error on a curve, largest for the inner follower).
TEST(TrackingLaws, EveryLawTracksAndKeepsTheFormation) {
  for (const TrackingLaw law : kLaws) {
    Scenario scenario = short_run(law);
    scenario.faults.pushes.clear();
    const Plan plan = plan_scenario(scenario);
    const RunSummary summary = summarize(scenario, plan, simulate(scenario, plan));
    for (const RobotMetrics& robot : summary.robots) {
      EXPECT_LT(robot.position_rmse_m, 0.3) << to_string(law) << " " << robot.name;
    }
    EXPECT_LT(summary.formation_rms_error_m, 0.15) << to_string(law);
  }
}

TEST(TrackingLaws, EveryLawRecoversFromAPush) {
  for (const TrackingLaw law : kLaws) {
    const Scenario scenario = short_run(law);
    const Plan plan = plan_scenario(scenario);
    const RunSummary summary = summarize(scenario, plan, simulate(scenario, plan));
    ASSERT_EQ(summary.faults.size(), 1U);
    ASSERT_TRUE(summary.faults[0].recovery_time_s.has_value()) << to_string(law);
    EXPECT_LT(*summary.faults[0].recovery_time_s, 20.0) << to_string(law);
  }
}

// Each look-ahead point lies about the look-ahead distance from the robot's estimate and on its reference
// path: the leader's exactly (to the chords between its samples), a follower's to its parent's errors,
// since its path is moved onto the reference its parent's broadcast gives.
TEST(TrackingLaws, TheLookaheadPointIsOnTheReferencePathAheadOfTheRobot) {
  for (const TrackingLaw law : {TrackingLaw::pure_pursuit, TrackingLaw::regulated_pure_pursuit}) {
    Scenario scenario = short_run(law);
    scenario.faults.pushes.clear();
    const Plan plan = plan_scenario(scenario);
    const SimResult result = simulate(scenario, plan);
    const PursuitParams& p = scenario.control.pursuit;
    for (std::size_t r = 0; r < result.robots.size(); ++r) {
      const RobotTrace& trace = result.robots[r];
      std::size_t pursued = 0;
      for (std::size_t k = 0; k < result.times.size(); k += 50) {
        if (trace.status[k] != AgentStatus::tracking || result.times[k] > plan.leader.duration() - 5.0) continue;
        ASSERT_TRUE(trace.lookahead[k].has_value()) << trace.name << " at " << result.times[k];
        ++pursued;
        const Eigen::Vector2d look = *trace.lookahead[k];
        const double ahead = std::hypot(look.x() - trace.estimate[k].x, look.y() - trace.estimate[k].y);
        const double expected = law == TrackingLaw::pure_pursuit
                                    ? p.lookahead_dist
                                    : lookahead_distance(trace.command[k > 0 ? k - 1 : 0].v, p);
        EXPECT_NEAR(ahead, expected, 0.02) << trace.name << " at " << result.times[k];
        double nearest = 1e300;
        for (double dt = 0.0; dt <= 4.0; dt += 0.01) {
          const ReferenceState ref = reference_at(plan, r, result.times[k] + dt);
          nearest = std::min(nearest, std::hypot(ref.x - look.x(), ref.y - look.y()));
        }
        EXPECT_LT(nearest, r == 0 ? 0.005 : 0.3) << trace.name << " at " << result.times[k];
      }
      EXPECT_GT(pursued, 50U) << trace.name;
    }
  }
}

TEST(TrackingLaws, KanayamaHasNoLookaheadAndRobotsCsvGainsItsColumnsOnlyUnderPursuit) {
  for (const TrackingLaw law : kLaws) {
    const Scenario scenario = first_seconds(law);
    const Plan plan = plan_scenario(scenario);
    const io::ScenarioFile file{scenario, {}};
    report::RunSession session(file, plan);
    simulate(scenario, plan, session);
    session.finish();
    const std::string csv = session.robots_csv();
    const std::string header = csv.substr(0, csv.find('\n'));
    const bool pursuit = law != TrackingLaw::kanayama;
    EXPECT_EQ(header.ends_with(",status,x_look,y_look"), pursuit) << header;
    EXPECT_EQ(header.ends_with(",status"), !pursuit) << header;
    // The DDS world's session: no look-ahead columns whatever the law.
    report::RunSession world(file, plan, false);
    simulate(scenario, plan, world);
    world.finish();
    EXPECT_TRUE(world.robots_csv().substr(0, world.robots_csv().find('\n')).ends_with(",status"));
  }
  Scenario open_loop = short_run(TrackingLaw::pure_pursuit);
  open_loop.control.mode = ControlMode::open_loop;
  EXPECT_FALSE(io::pursues(open_loop));
}

TEST(TrackingLaws, TheReportNamesTheLawAndCarriesTheLookaheadPoints) {
  for (const TrackingLaw law : kLaws) {
    const Scenario scenario = first_seconds(law);
    const Plan plan = plan_scenario(scenario);
    report::DrawnRun drawn(plan, TimeGrid(3.0, scenario.sim.dt).size());
    simulate(scenario, plan, drawn);
    const RunSummary summary = summarize(scenario, plan, simulate(scenario, plan));
    const nlohmann::json data = report::run_report_data({scenario, {}}, plan, drawn, summary, "laws");
    EXPECT_EQ(data.at("law"), to_string(law));
    EXPECT_EQ(data.at("series").at("left").contains("x_look"), law != TrackingLaw::kanayama);
  }
}

TEST(TrackingLaws, APursuitRunIsDeterministic) {
  const Scenario scenario = short_run(TrackingLaw::regulated_pure_pursuit);
  const Plan plan = plan_scenario(scenario);
  std::ostringstream first;
  std::ostringstream second;
  io::write_robots_csv(first, simulate(scenario, plan), {}, true);
  io::write_robots_csv(second, simulate(scenario, plan, {}, 2), {}, true);
  EXPECT_EQ(first.str(), second.str());
}

}  // namespace
}  // namespace formation
