// The cost model's measurements (docs/design.md, "The cost model"): the time of one work unit of each
// stage that the budget bounds, reported as the counter ns_per_unit. Each case runs one stage on an input
// large enough that its fixed costs vanish, and divides by the units the stage counts.

#include <benchmark/benchmark.h>

#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "formation/io/plan_output.hpp"
#include "formation/io/run_output.hpp"
#include "formation/planning/plan.hpp"
#include "formation/planning/plan_work.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/simulator.hpp"
#include "grid_scenario.hpp"

namespace {

using formation::Plan;
using formation::Scenario;

void report_units(benchmark::State& state, double units_per_iteration) {
  state.counters["units"] = units_per_iteration;
  state.counters["ns_per_unit"] =
      benchmark::Counter(units_per_iteration * 1e-9 * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// A plan pass: one robot-sample (a reference, its violation tracker, the closest approach).
void BM_PlanPassPerRobotSample(benchmark::State& state) {
  const Scenario scenario = formation::bench::grid_scenario(1000);
  double units = 0.0;
  for (auto _ : state) {
    Plan plan = formation::plan_scenario(scenario, [&](double, double done) { units = done; });
    benchmark::DoNotOptimize(plan);
  }
  report_units(state, units);
}
BENCHMARK(BM_PlanPassPerRobotSample)->Unit(benchmark::kMillisecond)->Iterations(3);

// A time-scaling pass (the wheel loads and the limits they lower, on top of a plan pass), per robot-sample:
// straight, so that the first pass finds nothing to lower and no re-plan follows.
void BM_TimeScalingPassPerRobotSample(benchmark::State& state) {
  Scenario scenario = formation::bench::grid_scenario(1000);
  scenario.leader.time_scaling = formation::TimeScaling::automatic;
  const double samples = static_cast<double>(formation::TimeGrid(60.0, scenario.sim.dt).size()) * 1000.0;
  for (auto _ : state) {
    Plan plan = formation::plan_scenario(scenario);
    benchmark::DoNotOptimize(plan);
  }
  report_units(state, samples);
}
BENCHMARK(BM_TimeScalingPassPerRobotSample)->Unit(benchmark::kMillisecond)->Iterations(3);

// A tree's frames: a chain of 999 followers (bench/grid_scenario.hpp), per frame the sampler makes
// (formation::tree_frames_per_sample); the robots' references ride along, so this is an upper bound.
void BM_TreeFrame(benchmark::State& state) {
  const Plan plan = formation::plan_scenario(formation::bench::chain_scenario(1000));
  const double frames = static_cast<double>(formation::tree_frames_per_sample(plan.followers));
  constexpr std::size_t kSamples = 200;
  for (auto _ : state) {
    formation::PlanSampler sampler(plan);
    for (std::size_t k = 0; k < kSamples; ++k) benchmark::DoNotOptimize(sampler.at(plan.times[k]));
  }
  report_units(state, frames * kSamples);
}
BENCHMARK(BM_TreeFrame)->Unit(benchmark::kMillisecond);

// The same frames as a plan pass makes them (formation::PassSampler), which is what the budget counts.
void BM_TreeFramePass(benchmark::State& state) {
  const Plan plan = formation::plan_scenario(formation::bench::chain_scenario(1000));
  const double frames = static_cast<double>(formation::tree_frames_per_sample(plan.followers));
  constexpr std::size_t kSamples = 200;
  for (auto _ : state) {
    formation::PassSampler sampler(plan);
    for (std::size_t k = 0; k < kSamples; ++k) benchmark::DoNotOptimize(sampler.sample(k));
  }
  report_units(state, frames * kSamples);
}
BENCHMARK(BM_TreeFramePass)->Unit(benchmark::kMillisecond);

// A point of the leader's path at an arc length (the arc-length inversion, the polynomial, the frame): in
// units of a tree frame it is formation::kLeaderFrameWeight.
void BM_LeaderPathPoint(benchmark::State& state) {
  const Plan plan = formation::plan_scenario(Scenario{});
  constexpr std::size_t kPoints = 10000;
  const double length = plan.leader.arc().length();
  for (auto _ : state) {
    for (std::size_t k = 0; k < kPoints; ++k) {
      benchmark::DoNotOptimize(plan.leader.geometry_at(length * static_cast<double>(k) / kPoints));
    }
  }
  report_units(state, static_cast<double>(kPoints));
}
BENCHMARK(BM_LeaderPathPoint)->Unit(benchmark::kMillisecond);

// A run step of one robot, with RunMetrics, on one thread.
void BM_RunStepPerRobot(benchmark::State& state) {
  Scenario scenario = formation::bench::grid_scenario(100);
  scenario.sim.duration = 20.0;
  const Plan plan = formation::plan_scenario(scenario);
  const double steps = static_cast<double>(formation::TimeGrid(formation::run_duration(scenario, plan), 0.01).size());
  for (auto _ : state) {
    formation::RunMetrics metrics(scenario, plan);
    formation::simulate(scenario, plan, metrics, {}, 1);
    benchmark::DoNotOptimize(metrics.summary());
  }
  report_units(state, steps * 100.0);
}
BENCHMARK(BM_RunStepPerRobot)->Unit(benchmark::kMillisecond)->Iterations(1);

// Pair tracking: RunMetrics' step with 1000 robots 3 m apart whose footprints (robot.radius 15 m) overlap
// all their neighbours', every pair within 30 m a collision and a near miss, per pair it checks (run_pairs).
void BM_PairCheck(benchmark::State& state) {
  Scenario scenario = formation::bench::grid_scenario(1000);
  scenario.robot.radius = 15.0;
  const Plan plan = formation::plan_scenario(scenario);
  std::vector<formation::RobotSample> robots(plan.robots.size());
  formation::PlanSampler sampler(plan);
  const std::vector<formation::ReferenceState>& start = sampler.at(0.0);
  for (std::size_t r = 0; r < robots.size(); ++r) {
    robots[r].reference = start[r];
    robots[r].truth = robots[r].estimate = {start[r].x, start[r].y, start[r].heading};
  }
  const formation::RunPairs pairs = formation::run_pairs(scenario, plan);
  formation::RunMetrics metrics(scenario, plan);
  std::size_t k = 0;
  for (auto _ : state) metrics.on_step(k++, 0.0, robots);
  // A step's robots cost what BM_RunStepPerRobot's do; this counts the step's pairs and its robots' rows
  // of metrics alike, an upper bound per pair.
  report_units(state, static_cast<double>(pairs.proximity + pairs.formation));
  state.counters["pairs"] = static_cast<double>(pairs.proximity + pairs.formation);
}
BENCHMARK(BM_PairCheck)->Unit(benchmark::kMillisecond);

// A row of plan.csv (a reference, the paper's velocities, 15 numbers formatted), a follower's.
void BM_PlanCsvRow(benchmark::State& state) {
  const Plan plan = formation::plan_scenario(Scenario{});
  for (auto _ : state) {
    std::ostringstream out;
    formation::io::write_plan_csv(out, plan);
    benchmark::DoNotOptimize(out.str());
  }
  report_units(state, static_cast<double>(plan.times.size() * plan.robots.size()));
}
BENCHMARK(BM_PlanCsvRow)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
