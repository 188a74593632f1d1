// The planner's cost: the whole default plan (path, arc-length table, profile, three robots' references
// at sim.dt = 0.01 s, the paper's velocities and the feasibility scan), and its innermost loop on its
// own, the leader's state sampled over the whole duration at dt = 0.01 s. Built, not run, by the tests.

#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "formation/planning/arc_length.hpp"
#include "formation/planning/plan.hpp"
#include "formation/planning/trajectory.hpp"
#include "formation/sim/scenario.hpp"
#include "grid_scenario.hpp"

namespace {

using formation::Plan;
using formation::Scenario;

constexpr double kSampleDt = 0.01;  // s, the default sim.dt

void BM_MakePlanDefault(benchmark::State& state) {
  std::size_t samples = 0;
  std::size_t robots = 0;
  for (auto _ : state) {
    Plan plan = formation::plan_scenario(Scenario{});
    samples = plan.times.size();
    robots = plan.robots.size();
    benchmark::DoNotOptimize(plan);
  }
  // Robot references per second.
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(samples * robots));
  state.counters["samples"] = static_cast<double>(samples);
}
BENCHMARK(BM_MakePlanDefault)->Unit(benchmark::kMillisecond);

void BM_LeaderStateAtWholeDuration(benchmark::State& state) {
  const Plan plan = formation::plan_scenario(Scenario{});
  const formation::LeaderTrajectory& leader = plan.leader;
  const std::vector<double> times = formation::sample_times(leader.duration(), kSampleDt);
  for (auto _ : state) {
    double checksum = 0.0;
    for (const double t : times) {
      const formation::ReferenceState s = leader.state_at(t);
      checksum += s.x + s.omega;
    }
    benchmark::DoNotOptimize(checksum);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(times.size()));
  state.counters["samples"] = static_cast<double>(times.size());
}
BENCHMARK(BM_LeaderStateAtWholeDuration)->Unit(benchmark::kMillisecond);

// A follower's reference at 10^6 random times, one reference_at call each: the C++ loop that the Python
// module's Plan.reference runs (bench/bench_python_reference.py times that call on the same times).
void BM_ReferenceAtMillionTimes(benchmark::State& state) {
  const Plan plan = formation::plan_scenario(Scenario{});
  std::vector<double> times(1'000'000);
  std::uint64_t bits = 20261216;
  for (double& t : times) {
    bits = bits * 6364136223846793005ULL + 1442695040888963407ULL;  // a fixed LCG: the same times every run
    t = static_cast<double>(bits >> 11) * 0x1.0p-53 * plan.leader.duration();
  }
  for (auto _ : state) {
    double checksum = 0.0;
    for (const double t : times) {
      const formation::ReferenceState s = formation::reference_at(plan, 1, t);
      checksum += s.x + s.v_right;
    }
    benchmark::DoNotOptimize(checksum);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(times.size()));
}
BENCHMARK(BM_ReferenceAtMillionTimes)->Unit(benchmark::kMillisecond);

// The arc-length inverse alone, the part of state_at that dominates it.
void BM_ParameterAtWholeLength(benchmark::State& state) {
  const Plan plan = formation::plan_scenario(Scenario{});
  const formation::ArcLengthTable& arc = plan.leader.arc();
  constexpr int kQueries = 10000;
  for (auto _ : state) {
    double checksum = 0.0;
    for (int i = 0; i <= kQueries; ++i) checksum += arc.parameter_at(arc.length() * i / kQueries);
    benchmark::DoNotOptimize(checksum);
  }
  state.SetItemsProcessed(state.iterations() * (kQueries + 1));
}
BENCHMARK(BM_ParameterAtWholeLength)->Unit(benchmark::kMillisecond);

// Swarms: a grid of state.range(0) robots planned for 60 s at sim.dt (grid_scenario.hpp).
void BM_MakePlanGrid(benchmark::State& state) {
  const Scenario scenario = formation::bench::grid_scenario(static_cast<std::size_t>(state.range(0)));
  std::size_t samples = 0;
  for (auto _ : state) {
    Plan plan = formation::plan_scenario(scenario);
    samples = plan.times.size() * plan.robots.size();
    benchmark::DoNotOptimize(plan);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(samples));
  state.counters["robot_samples"] = static_cast<double>(samples);
  state.counters["peak_MB"] = formation::bench::peak_memory_mb();
}
BENCHMARK(BM_MakePlanGrid)->Arg(100)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
