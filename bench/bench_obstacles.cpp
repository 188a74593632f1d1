// The clearance check's cost: the swarm plan of bench_plan's BM_MakePlanGrid (a grid of N robots 3 m
// apart, 60 s at sim.dt) with and without M obstacles strewn between the robots' lanes across the
// ground the formation sweeps, so that every robot passes obstacles all the way and none is hit.
// Built, not run, by the tests.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdint>
#include <set>
#include <vector>

#include "formation/planning/plan.hpp"
#include "formation/sim/scenario.hpp"
#include "grid_scenario.hpp"

namespace {

using formation::Plan;
using formation::Scenario;

// `count` obstacles, circles and squares alternately, halfway between neighbouring lanes of the grid's
// robots at random x over the swept ground (a fixed LCG: the same field every run).
Scenario obstacle_scenario(std::size_t robots, std::size_t count) {
  Scenario scenario = formation::bench::grid_scenario(robots);
  if (count == 0) return scenario;
  Scenario coarse = scenario;
  coarse.sim.dt = 0.1;
  const Plan layout = formation::plan_scenario(coarse);
  formation::PlanSampler sampler(layout);
  std::set<double> lanes;
  double min_x = 0.0;
  for (const formation::ReferenceState& s : sampler.at(0.0)) {
    lanes.insert(s.y);
    min_x = std::min(min_x, s.x);
  }
  const std::vector<double> y(lanes.begin(), lanes.end());
  const double max_x = scenario.leader.goal.x;
  std::uint64_t bits = 20261224;
  const auto uniform = [&bits] {
    bits = bits * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(bits >> 11) * 0x1.0p-53;
  };
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t lane =
        std::min(y.size() - 2, static_cast<std::size_t>(uniform() * static_cast<double>(y.size() - 1)));
    const Eigen::Vector2d c(min_x + uniform() * (max_x - min_x), 0.5 * (y[lane] + y[lane + 1]));
    if (i % 2 == 0) {
      scenario.obstacles.obstacles.push_back(formation::Obstacle::circle(c, 0.4));
    } else {
      const double h = 0.35;
      scenario.obstacles.obstacles.push_back(
          formation::Obstacle::polygon({c + Eigen::Vector2d(-h, -h), c + Eigen::Vector2d(h, -h),
                                        c + Eigen::Vector2d(h, h), c + Eigen::Vector2d(-h, h)}));
    }
  }
  return scenario;
}

// state.range(0) robots, state.range(1) obstacles (0: the plan without obstacles, to compare against).
void BM_MakePlanGridObstacles(benchmark::State& state) {
  const Scenario scenario =
      obstacle_scenario(static_cast<std::size_t>(state.range(0)), static_cast<std::size_t>(state.range(1)));
  std::size_t samples = 0;
  bool drivable = false;
  for (auto _ : state) {
    Plan plan = formation::plan_scenario(scenario);
    samples = plan.times.size() * plan.robots.size();
    drivable = plan.is_drivable();
    benchmark::DoNotOptimize(plan);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(samples));
  state.counters["robot_samples"] = static_cast<double>(samples);
  state.counters["drivable"] = drivable ? 1.0 : 0.0;
}
BENCHMARK(BM_MakePlanGridObstacles)
    ->Args({1000, 0})
    ->Args({1000, 1000})
    ->Args({10000, 0})
    ->Args({10000, 1000})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
