// The streaming run (run_observer.hpp, run_summary.hpp's RunMetrics, io/run_output.hpp's RobotsCsvWriter,
// report_data.hpp's DrawnRun): the same bytes whatever the number of threads, metrics accumulated as the
// run goes equal to a brute-force pass over the whole recorded run, near misses and collisions equal to
// a check of every pair at every step, and the pairs whose distances are reported chosen as documented.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/io/run_output.hpp"
#include "formation/report/report_data.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/simulator.hpp"
#include "support/scenarios.hpp"

namespace formation {
namespace {

// A grid large enough that the simulator shares its robots between threads (64 and more), run briefly.
Scenario parallel_grid() { return test_support::grid_to({30.0, 4.0, 0.0}, 71, 8, 4.0); }

std::string csv_of(const SimResult& result) {
  std::ostringstream out;
  io::write_robots_csv(out, result);
  return out.str();
}

std::string summary_of(const Scenario& scenario, const Plan& plan, const SimResult& result) {
  return io::summary_to_json(summarize(scenario, plan, result)).dump();
}

TEST(StreamingRun, TheSameBytesWithOneTwoAndThreeThreads) {
  const Scenario scenario = parallel_grid();
  const Plan plan = plan_scenario(scenario);
  ASSERT_GE(plan.robots.size(), 64U) << "too small to be stepped in parallel";
  const SimResult one = simulate(scenario, plan, {}, 1);
  const std::string csv = csv_of(one);
  const std::string summary = summary_of(scenario, plan, one);
  for (const int threads : {2, 3}) {
    const SimResult many = simulate(scenario, plan, {}, threads);
    EXPECT_EQ(csv_of(many), csv) << threads << " threads";
    EXPECT_EQ(summary_of(scenario, plan, many), summary) << threads << " threads";
  }
}

// A formation whose followers all follow the leader runs each step's acts and the advance to the next step
// in one pass over each range of robots; a tree runs them level by level, then advances. Each robot's work
// depends only on its own state and its parent's broadcasts (the safety filter off) and its draws only on its
// index, so the flat grid's robots must do, to the bit, what the same robots do with one more robot behind
// the last, which makes the formation a tree of three levels. Pushes and the last step take the level by
// level path in both.
TEST(StreamingRun, AFlatFormationRunsAsTheSameRobotsInATree) {
  Scenario flat = parallel_grid();
  flat.sim.duration = 1.5;
  flat.formation.followers = formation_followers(flat.formation);
  flat.formation.shape = FormationShape::custom;
  flat.faults.pushes.push_back({flat.formation.followers[40].name, 0.705, {0.1, -0.05}});
  Scenario tree = flat;
  const FollowerSpec& last = flat.formation.followers.back();
  tree.formation.followers.push_back({"behind", {-3.0, 0.0}, last.name});
  const Plan flat_plan = plan_scenario(flat);
  const Plan tree_plan = plan_scenario(tree);
  ASSERT_GE(flat_plan.robots.size(), 64U) << "too small to be stepped in parallel";
  ASSERT_EQ(tree_plan.robots.size(), flat_plan.robots.size() + 1);
  for (const int threads : {1, 2}) {
    SimResult in_flat = simulate(flat, flat_plan, {}, threads);
    SimResult in_tree = simulate(tree, tree_plan, {}, threads);
    in_tree.robots.pop_back();
    EXPECT_EQ(csv_of(in_flat), csv_of(in_tree)) << threads << " threads";
    for (std::size_t r = 0; r < in_flat.robots.size(); ++r) {
      const std::vector<FixSample>& a = in_flat.robots[r].fixes;
      const std::vector<FixSample>& b = in_tree.robots[r].fixes;
      ASSERT_EQ(a.size(), b.size()) << r;
      for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].status, b[i].status) << r << " " << i;
        EXPECT_EQ(a[i].position, b[i].position) << r << " " << i;
      }
    }
  }
}

// The metrics accumulated as the run goes, their per-robot and per-pair parts on the simulator's threads
// (RunObserver::step_parts), against the same run recorded on one thread and replayed (no parts): the same
// summary to the byte, with a push (a step that advances, pushes and senses apart), the safety filter on
// (its hold clocks) and an obstacle the grid passes (the clearances).
TEST(StreamingRun, MetricsStreamedOnAnyNumberOfThreadsEqualTheRecordedRunReplayed) {
  Scenario scenario = parallel_grid();
  scenario.faults.pushes = {{"f40", 1.0, {0.5, 0.3}}, {"f3", 2.0, {-0.2, 0.4}}};
  scenario.safety.enabled = true;
  scenario.obstacles.obstacles = {Obstacle::circle({15.0, 20.0}, 1.0, "post")};
  const Plan plan = plan_scenario(scenario);
  ASSERT_GE(plan.robots.size(), 64U) << "too small to be stepped in parallel";
  RunMetrics probe(scenario, plan);
  ASSERT_GT(probe.step_parts(0, 0.0, std::vector<RobotSample>(plan.robots.size())), 2U) << "robots' and pairs' parts";
  std::vector<std::string> names;
  for (const RobotPlan& robot : plan.robots) names.push_back(robot.name);
  const SimResult one = simulate(scenario, plan, {}, 1);
  const std::string replayed = summary_of(scenario, plan, one);
  for (const int threads : {1, 2, 3}) {
    RunMetrics metrics(scenario, plan);
    TraceRecorder recorder(names);
    ObserverList observers({&recorder, &metrics});
    simulate(scenario, plan, observers, {}, threads);
    EXPECT_EQ(io::summary_to_json(metrics.summary()).dump(), replayed) << threads << " threads";
    EXPECT_EQ(csv_of(recorder.result()), csv_of(one)) << threads << " threads";
  }
}

// Counts the parts it is handed, each with the step it was asked for.
class PartCounter final : public RunObserver {
 public:
  explicit PartCounter(std::size_t parts) : parts_(parts) {}
  void on_fix(std::size_t, const FixSample&) override {}
  void on_step(std::size_t, double, const std::vector<RobotSample>&) override {}
  std::size_t step_parts(std::size_t, double, const std::vector<RobotSample>&) override { return parts_; }
  void on_step_part(std::size_t part) override { handed.push_back(part); }
  std::vector<std::size_t> handed;

 private:
  std::size_t parts_;
};

TEST(StreamingRun, AListNumbersItsObserversPartsOneAfterAnother) {
  PartCounter none(0), three(3), two(2);
  ObserverList list({&none, &three, &two});
  const std::vector<RobotSample> robots(2);
  ASSERT_EQ(list.step_parts(0, 0.0, robots), 5U);
  for (const std::size_t part : {4U, 0U, 3U, 2U, 1U, 5U, 99U}) list.on_step_part(part);
  EXPECT_TRUE(none.handed.empty());
  EXPECT_EQ(three.handed, (std::vector<std::size_t>{0, 2, 1}));
  EXPECT_EQ(two.handed, (std::vector<std::size_t>{1, 0})) << "parts beyond the last are nobody's";
}

// Robot metrics, pair metrics and the formation's RMS by brute force over the recorded run.
struct Expected {
  double position_rmse{0.0};
  double position_max{0.0};
  double heading_rmse{0.0};
  double estimate_rmse{0.0};
  double v_rmse{0.0};
  double uwb_rmse{0.0};
  std::size_t fixes{0};
};

// The metrics' distance: the square root of the sum of squares (run_summary.cpp; no overflow within kCoordinate).
double length(double dx, double dy) { return std::sqrt(dx * dx + dy * dy); }

double rms(const std::vector<double>& values) {
  double sum = 0.0;
  for (const double v : values) sum += v * v;
  return values.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(values.size()));
}

TEST(StreamingRun, MetricsAsTheRunGoesEqualABruteForcePassOverTheWholeRun) {
  Scenario scenario = parallel_grid();
  scenario.formation.count = 24;  // above 20 robots: the formation's edges, not every pair
  scenario.formation.columns = 5;
  scenario.faults.pushes = {{"f3", 1.5, {0.4, -0.2}}};
  const Plan plan = plan_scenario(scenario);
  const SimResult result = simulate(scenario, plan);
  const RunSummary summary = summarize(scenario, plan, result);
  ASSERT_EQ(summary.robots.size(), result.robots.size());
  EXPECT_EQ(summary.duration_s, result.times.back());
  for (std::size_t r = 0; r < result.robots.size(); ++r) {
    const RobotTrace& trace = result.robots[r];
    std::vector<double> position, heading, estimate, v, uwb;
    for (std::size_t k = 0; k < trace.truth.size(); ++k) {
      position.push_back(length(trace.truth[k].x - trace.reference[k].x, trace.truth[k].y - trace.reference[k].y));
      heading.push_back(wrap_angle(trace.truth[k].heading - trace.reference[k].heading));
      estimate.push_back(length(trace.estimate[k].x - trace.truth[k].x, trace.estimate[k].y - trace.truth[k].y));
      v.push_back(trace.v[k] - trace.reference[k].v);
    }
    for (const FixSample& fix : trace.fixes) {
      if (fix.status == UwbStatus::ok) uwb.push_back((fix.position - fix.truth).norm());
    }
    const RobotMetrics& metrics = summary.robots[r];
    EXPECT_EQ(metrics.name, trace.name);
    EXPECT_EQ(metrics.position_rmse_m, rms(position)) << trace.name;
    EXPECT_EQ(metrics.position_max_m, *std::max_element(position.begin(), position.end())) << trace.name;
    EXPECT_EQ(metrics.heading_rmse_rad, rms(heading)) << trace.name;
    EXPECT_EQ(metrics.estimate_rmse_m, rms(estimate)) << trace.name;
    EXPECT_EQ(metrics.v_rmse_mps, rms(v)) << trace.name;
    EXPECT_EQ(metrics.uwb_rmse_m, rms(uwb)) << trace.name;
    EXPECT_EQ(metrics.fixes, trace.fixes.size()) << trace.name;
  }
  // Each reported pair's errors, and the formation's RMS over all pairs and times (summed in another
  // order here, so to a relative 1e-12).
  const auto pairs = formation_pairs(plan);
  ASSERT_EQ(summary.pairs.size(), pairs.size());
  double sum = 0.0;
  std::size_t count = 0;
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const RobotTrace& a = result.robots[pairs[p].first];
    const RobotTrace& b = result.robots[pairs[p].second];
    std::vector<double> error;
    for (std::size_t k = 0; k < result.times.size(); ++k) {
      error.push_back(length(a.truth[k].x - b.truth[k].x, a.truth[k].y - b.truth[k].y) -
                      length(a.reference[k].x - b.reference[k].x, a.reference[k].y - b.reference[k].y));
      sum += error.back() * error.back();
      ++count;
    }
    EXPECT_EQ(summary.pairs[p].a, a.name);
    EXPECT_EQ(summary.pairs[p].b, b.name);
    EXPECT_EQ(summary.pairs[p].rms_error_m, rms(error));
  }
  EXPECT_NEAR(summary.formation_rms_error_m, std::sqrt(sum / static_cast<double>(count)),
              1e-12 * summary.formation_rms_error_m);
  // The push: its peak is the pushed robot's largest tracking error after the push.
  ASSERT_EQ(summary.faults.size(), 1U);
  const RobotTrace& pushed = result.robots[plan.index_of("f3").value()];
  double peak = 0.0;
  for (std::size_t k = 0; k < result.times.size(); ++k) {
    if (result.times[k] > 1.5) {
      peak = std::max(peak,
                      length(pushed.truth[k].x - pushed.reference[k].x, pushed.truth[k].y - pushed.reference[k].y));
    }
  }
  EXPECT_EQ(summary.faults[0].peak_error_m, peak);
  EXPECT_GT(peak, 0.3);
}

// Every episode of a pair closer than `limit`, by checking every pair at every step.
std::vector<ProximityEvent> brute_force_events(const SimResult& result, double limit) {
  std::vector<ProximityEvent> events;
  std::map<std::pair<std::size_t, std::size_t>, std::size_t> open;
  for (std::size_t k = 0; k < result.times.size(); ++k) {
    std::set<std::pair<std::size_t, std::size_t>> close;
    for (std::size_t a = 0; a < result.robots.size(); ++a) {
      for (std::size_t b = a + 1; b < result.robots.size(); ++b) {
        const Pose2& pa = result.robots[a].truth[k];
        const Pose2& pb = result.robots[b].truth[k];
        const double d = std::hypot(pa.x - pb.x, pa.y - pb.y);
        if (!(d < limit)) continue;
        close.insert({a, b});
        const auto found = open.find({a, b});
        if (found == open.end()) {
          open[{a, b}] = events.size();
          events.push_back({result.robots[a].name, result.robots[b].name, result.times[k], d, result.times[k]});
        } else if (d < events[found->second].closest_m) {
          events[found->second].closest_m = d;
          events[found->second].closest_time_s = result.times[k];
        }
      }
    }
    std::erase_if(open, [&](const auto& entry) { return !close.contains(entry.first); });
  }
  return events;
}

void expect_events(const ProximityEvents& found, const std::vector<ProximityEvent>& expected, double limit) {
  EXPECT_EQ(found.limit_m, limit);
  EXPECT_EQ(found.count, expected.size());
  ASSERT_EQ(found.events.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(found.events[i].a, expected[i].a) << i;
    EXPECT_EQ(found.events[i].b, expected[i].b) << i;
    EXPECT_EQ(found.events[i].time_s, expected[i].time_s) << i;
    EXPECT_EQ(found.events[i].closest_m, expected[i].closest_m) << i;
    EXPECT_EQ(found.events[i].closest_time_s, expected[i].closest_time_s) << i;
  }
}

TEST(StreamingRun, NearMissesAndCollisionsAreEveryPairCloserThanTheLimitsAtEveryStep) {
  Scenario scenario;
  scenario.leader.start = {0.0, 0.0, 0.0};
  scenario.leader.goal = {20.0, 2.0, 0.0};
  scenario.formation.shape = FormationShape::custom;
  scenario.formation.followers = {{"a", {-2.0, 1.2}, "leader"},
                                  {"b", {-2.0, -1.2}, "leader"},
                                  {"c", {-4.0, 0.0}, "leader"},
                                  {"d", {-4.0, 1.5}, "c"}};
  scenario.robot.min_separation = 1.0;
  scenario.sim.duration = 12.0;
  // Pushes that send a into b's lane and d onto c: a near miss and a collision, each beginning and ending.
  scenario.faults.pushes = {{"a", 3.0, {0.0, -1.9}}, {"d", 6.0, {3.5, -1.2}}};
  const Plan plan = plan_scenario(scenario);
  const SimResult result = simulate(scenario, plan);
  const RunSummary summary = summarize(scenario, plan, result);
  const std::vector<ProximityEvent> near = brute_force_events(result, scenario.robot.min_separation);
  const std::vector<ProximityEvent> collisions = brute_force_events(result, 2.0 * scenario.robot.radius);
  EXPECT_GE(near.size(), 2U);
  EXPECT_GE(collisions.size(), 1U);
  expect_events(summary.near_misses, near, scenario.robot.min_separation);
  expect_events(summary.collisions, collisions, 2.0 * scenario.robot.radius);
  const nlohmann::json json = io::summary_to_json(summary);
  EXPECT_EQ(json.at("collisions").at("count").get<std::size_t>(), collisions.size());
  EXPECT_EQ(json.at("near_misses").at("events").size(), near.size());
}

TEST(StreamingRun, ASafeRunHasNoNearMissNorCollision) {
  const Scenario scenario = parallel_grid();
  const Plan plan = plan_scenario(scenario);
  const RunSummary summary = summarize(scenario, plan, simulate(scenario, plan));
  EXPECT_EQ(summary.near_misses.count, 0U);
  EXPECT_EQ(summary.collisions.count, 0U);
}

TEST(StreamingRun, ReplayingARecordedRunGivesTheSameRowsAsWritingThemAsItRuns) {
  Scenario scenario = parallel_grid();
  scenario.formation.count = 5;
  const Plan plan = plan_scenario(scenario);
  const std::size_t steps = TimeGrid(run_duration(scenario, plan), scenario.sim.dt).size();
  std::vector<std::string> names;
  for (const RobotPlan& robot : plan.robots) names.push_back(robot.name);
  const io::RowSelection rows{7, {true, false, true, false, false, true}};
  std::ostringstream live;
  io::RobotsCsvWriter writer(live, names, steps, rows);
  TraceRecorder recorder(names);
  ObserverList both({&writer, &recorder});
  simulate(scenario, plan, both);
  std::ostringstream replayed;
  io::write_robots_csv(replayed, recorder.result(), rows);
  EXPECT_EQ(live.str(), replayed.str());
  // Every 7th step and the last, of the three chosen robots.
  std::size_t lines = 0;
  std::set<std::string> written;
  std::istringstream in(live.str());
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    ++lines;
    const std::size_t comma = line.find(',');
    written.insert(line.substr(comma + 1, line.find(',', comma + 1) - comma - 1));
  }
  EXPECT_EQ(lines, 3 * ((steps - 1) / 7 + 1 + ((steps - 1) % 7 != 0 ? 1 : 0)));
  EXPECT_EQ(written, (std::set<std::string>{names[0], names[2], names[5]}));
}

TEST(StreamingRun, TheReportDrawsTheDecimatedStepsOfTheFirstRobots) {
  Scenario scenario = parallel_grid();
  scenario.formation.count = static_cast<int>(report::kMaxDrawnRobots) + 10;
  scenario.sim.duration = 30.0;  // more steps than a series draws
  const Plan plan = plan_scenario(scenario);
  const SimResult result = simulate(scenario, plan);
  report::DrawnRun drawn(plan, result.times.size());
  replay(result, drawn);
  const std::vector<std::size_t>& indices = drawn.indices();
  ASSERT_LE(indices.size(), report::kMaxPointsPerSeries + 1);
  EXPECT_EQ(indices.front(), 0U);
  EXPECT_EQ(indices.back(), result.times.size() - 1);
  ASSERT_EQ(drawn.result().times.size(), indices.size());
  for (std::size_t r = 0; r < plan.robots.size(); ++r) {
    const RobotTrace& kept = drawn.result().robots[r];
    if (r >= report::kMaxDrawnRobots) {
      EXPECT_TRUE(kept.truth.empty()) << r;
      continue;
    }
    ASSERT_EQ(kept.truth.size(), indices.size());
    for (std::size_t j = 0; j < indices.size(); ++j) {
      EXPECT_EQ(drawn.result().times[j], result.times[indices[j]]);
      EXPECT_EQ(kept.truth[j].x, result.robots[r].truth[indices[j]].x);
      EXPECT_EQ(kept.reference[j].y, result.robots[r].reference[indices[j]].y);
    }
  }
}

// formation_pairs: every pair up to 20 robots; above, each follower with its parent and each robot with
// every robot as near as its nearest at the start, checked by brute force.
TEST(FormationPairs, AllPairsUpToTwentyRobotsThenTheEdges) {
  for (const int count : {19, 20, 45, 120}) {
    Scenario scenario;
    scenario.formation.shape = FormationShape::grid;
    scenario.formation.count = count;
    scenario.formation.columns = 7;
    scenario.formation.spacing = 2.5;
    const Plan plan = plan_scenario(scenario);
    const std::size_t n = plan.robots.size();
    const auto pairs = formation_pairs(plan);
    std::set<std::pair<std::size_t, std::size_t>> expected;
    if (n <= 20) {
      for (std::size_t a = 0; a < n; ++a) {
        for (std::size_t b = a + 1; b < n; ++b) expected.insert({a, b});
      }
    } else {
      std::vector<ReferenceState> start;
      for (std::size_t r = 0; r < n; ++r) start.push_back(reference_at(plan, r, 0.0));
      const auto distance = [&](std::size_t a, std::size_t b) {
        return std::hypot(start[a].x - start[b].x, start[a].y - start[b].y);
      };
      for (std::size_t i = 1; i < n; ++i) expected.insert({*plan.parent_of(i), i});
      for (std::size_t i = 0; i < n; ++i) {
        double nearest = INFINITY;
        for (std::size_t j = 0; j < n; ++j) {
          if (j != i) nearest = std::min(nearest, distance(i, j));
        }
        for (std::size_t j = 0; j < n; ++j) {
          if (j != i && distance(i, j) <= nearest * (1.0 + 1e-9)) expected.insert({std::min(i, j), std::max(i, j)});
        }
      }
      EXPECT_LE(pairs.size(), 5 * n) << "linear in the robots";
    }
    EXPECT_EQ(std::set(pairs.begin(), pairs.end()), expected) << count;
    EXPECT_TRUE(std::is_sorted(pairs.begin(), pairs.end()));
  }
}

}  // namespace
}  // namespace formation
