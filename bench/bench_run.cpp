// The cost of a default run (`formation run` without its file writing): plan, closed-loop simulation
// of the three robots (motors, wheel PIDs, UWB fixes, EKFs, tracking) and the summary, each on its own
// and all together.

#include <benchmark/benchmark.h>

#include "formation/planning/plan.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/simulator.hpp"

namespace {

using formation::Plan;
using formation::Scenario;

void BM_PlanDefault(benchmark::State& state) {
  for (auto _ : state) {
    Plan plan = formation::make_plan(Scenario{});
    benchmark::DoNotOptimize(plan);
  }
}
BENCHMARK(BM_PlanDefault)->Unit(benchmark::kMillisecond);

void BM_SimulateDefault(benchmark::State& state) {
  const Scenario scenario{};
  const Plan plan = formation::make_plan(scenario);
  std::size_t samples = 0;
  for (auto _ : state) {
    formation::SimResult result = formation::simulate(scenario, plan);
    samples = result.times.size();
    benchmark::DoNotOptimize(result);
  }
  // Simulated robot-steps per second of wall time.
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(samples * plan.robots.size()));
  state.counters["simulated_s"] = formation::run_duration(scenario, plan);
}
BENCHMARK(BM_SimulateDefault)->Unit(benchmark::kMillisecond);

void BM_SummarizeDefault(benchmark::State& state) {
  const Scenario scenario{};
  const Plan plan = formation::make_plan(scenario);
  const formation::SimResult result = formation::simulate(scenario, plan);
  for (auto _ : state) {
    formation::RunSummary summary = formation::summarize(scenario, plan, result);
    benchmark::DoNotOptimize(summary);
  }
}
BENCHMARK(BM_SummarizeDefault)->Unit(benchmark::kMillisecond);

// What `formation run` computes for the default scenario.
void BM_RunDefault(benchmark::State& state) {
  for (auto _ : state) {
    const Scenario scenario{};
    const Plan plan = formation::make_plan(scenario);
    const formation::SimResult result = formation::simulate(scenario, plan);
    formation::RunSummary summary = formation::summarize(scenario, plan, result);
    benchmark::DoNotOptimize(summary);
  }
}
BENCHMARK(BM_RunDefault)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
