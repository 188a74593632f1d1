// The cost of a default run (`formation run` without its file writing): plan, closed-loop simulation
// of the three robots (motors, wheel PIDs, UWB fixes, EKFs, tracking) and the summary, each on its own
// and all together.

#include <benchmark/benchmark.h>

#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "formation/io/run_files.hpp"
#include "formation/io/run_output.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/simulator.hpp"
#include "grid_scenario.hpp"

namespace {

using formation::Plan;
using formation::Scenario;

void BM_PlanDefault(benchmark::State& state) {
  for (auto _ : state) {
    Plan plan = formation::plan_scenario(Scenario{});
    benchmark::DoNotOptimize(plan);
  }
}
BENCHMARK(BM_PlanDefault)->Unit(benchmark::kMillisecond);

// Formats every row as robots.csv would and keeps none: the disk's speed is not the simulator's.
class DiscardingBuffer final : public std::streambuf {
 protected:
  int_type overflow(int_type c) override { return traits_type::not_eof(c); }
  std::streamsize xsputn(const char*, std::streamsize count) override { return count; }
};

// What `formation run` simulates, its observers included: the metrics, robots.csv's rows at output.rate
// (formatted, then discarded) and nothing kept of the traces. The metrics' summary into `summary` if given.
std::size_t simulate_streaming(const Scenario& scenario, const Plan& plan, const formation::io::OutputParams& output,
                               int threads = 0, formation::RunSummary* summary = nullptr) {
  const std::size_t steps = formation::TimeGrid(formation::run_duration(scenario, plan), scenario.sim.dt).size();
  formation::RunMetrics metrics(scenario, plan);
  DiscardingBuffer discard;
  std::ostream text(&discard);
  std::vector<std::string> names;
  for (const formation::RobotPlan& robot : plan.robots) names.push_back(robot.name);
  formation::io::RobotsCsvWriter csv(text, names, steps, {formation::io::output_stride(output, scenario.sim.dt), {}});
  formation::ObserverList observers({&metrics, &csv});
  formation::simulate(scenario, plan, observers, {}, threads);
  formation::RunSummary summarized = metrics.summary();
  benchmark::DoNotOptimize(summarized);
  if (summary != nullptr) *summary = std::move(summarized);
  return steps;
}

void BM_SimulateDefault(benchmark::State& state) {
  const Scenario scenario{};
  const Plan plan = formation::plan_scenario(scenario);
  std::size_t samples = 0;
  for (auto _ : state) samples = simulate_streaming(scenario, plan, {});
  // Simulated robot-steps per second of wall time.
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(samples * plan.robots.size()));
  state.counters["simulated_s"] = formation::run_duration(scenario, plan);
}
BENCHMARK(BM_SimulateDefault)->Unit(benchmark::kMillisecond);

// Swarms: a grid of state.range(0) robots on state.range(1) threads, 60 s of robot time (grid_scenario.hpp),
// rows at 1 Hz.
void BM_SimulateGrid(benchmark::State& state) {
  Scenario scenario = formation::bench::grid_scenario(static_cast<std::size_t>(state.range(0)));
  scenario.safety.enabled = state.range(2) != 0;
  const Plan plan = formation::plan_scenario(scenario);
  formation::io::OutputParams output;
  output.rate = 1.0;
  std::size_t steps = 0;
  for (auto _ : state) steps = simulate_streaming(scenario, plan, output, static_cast<int>(state.range(1)));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(steps * plan.robots.size()));
  state.counters["real_time_fraction"] = benchmark::Counter(60.0 * static_cast<double>(state.iterations()),
                                                            benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["peak_MB"] = formation::bench::peak_memory_mb();
}
// Robots, threads, safety filter on.
BENCHMARK(BM_SimulateGrid)
    ->ArgsProduct({{100, 1000, 10000}, {1, 2}, {0, 1}})
    ->ArgNames({"robots", "threads", "safety"})
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

// A tree of followers costs what a flat formation does: 1000 robots as a grid (state.range(0) = 0, every
// follower following the leader) or as one chain 999 levels deep on the same places (1), planned
// (plan_scenario) or simulated for 60 s on one thread (bench/grid_scenario.hpp).
void BM_PlanGridOrChain(benchmark::State& state) {
  const Scenario scenario =
      state.range(0) == 0 ? formation::bench::grid_scenario(1000) : formation::bench::chain_scenario(1000);
  for (auto _ : state) {
    Plan plan = formation::plan_scenario(scenario);
    benchmark::DoNotOptimize(plan);
  }
}
BENCHMARK(BM_PlanGridOrChain)->Arg(0)->Arg(1)->ArgName("chain")->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_SimulateGridOrChain(benchmark::State& state) {
  Scenario scenario =
      state.range(0) == 0 ? formation::bench::grid_scenario(1000) : formation::bench::chain_scenario(1000);
  scenario.safety.enabled = state.range(1) != 0;
  const Plan plan = formation::plan_scenario(scenario);
  formation::io::OutputParams output;
  output.rate = 1.0;
  formation::RunSummary summary;
  for (auto _ : state) benchmark::DoNotOptimize(simulate_streaming(scenario, plan, output, 1, &summary));
  // What the robots did, which is what the filter has to do: how far the pairs were from their planned
  // distances, and the share of robot-steps whose command the filter changed.
  state.counters["formation_rms_m"] = summary.formation_rms_error_m;
  state.counters["filtered_share"] = summary.safety.time_share;
}
BENCHMARK(BM_SimulateGridOrChain)
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->ArgNames({"chain", "safety"})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

void BM_SummarizeDefault(benchmark::State& state) {
  const Scenario scenario{};
  const Plan plan = formation::plan_scenario(scenario);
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
    const Plan plan = formation::plan_scenario(scenario);
    const formation::SimResult result = formation::simulate(scenario, plan);
    formation::RunSummary summary = formation::summarize(scenario, plan, result);
    benchmark::DoNotOptimize(summary);
  }
}
BENCHMARK(BM_RunDefault)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
