// The safety filter's cost per robot-step: a robot driving through a ring of neighbours, 0, 8 and 32 of
// them, about half of whose constraints bind; and the check that lets a robot skip it (keeps_clear_of), on
// a ring 3 m out of neighbours moving as it does, as in the swarm benchmark's grid.

#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "formation/control/safety_filter.hpp"

namespace {

void BM_SafetyFilter(benchmark::State& state) {
  const auto count = static_cast<std::size_t>(state.range(0));
  std::vector<formation::NeighborState> neighbors;
  for (std::size_t k = 0; k < count; ++k) {
    const double a = 2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(count);
    neighbors.push_back({0.0, {1.2 * std::cos(a), 1.2 * std::sin(a), a + 1.0}, 0.5, 0.1, 0.02});
  }
  const formation::SafetyParams params;
  double heading = 0.0;
  for (auto _ : state) {
    const formation::SafetyOutcome out =
        formation::safety_filter({{0.0, 0.0, heading}, 0.02, 0.3, 0.5, 2.5}, {1.0, 0.2}, neighbors, params);
    benchmark::DoNotOptimize(out);
    heading = std::remainder(heading + 0.01, 2.0 * std::numbers::pi);
  }
}
BENCHMARK(BM_SafetyFilter)->Arg(0)->Arg(8)->Arg(32);

void BM_SafetyScreen(benchmark::State& state) {
  const auto count = static_cast<std::size_t>(state.range(0));
  const formation::SafetyParams params;
  std::vector<formation::NeighborState> neighbors;
  std::vector<formation::ControlledPoint> points;
  for (std::size_t k = 0; k < count; ++k) {
    const double a = 2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(count);
    neighbors.push_back({0.0, {3.0 * std::cos(a), 3.0 * std::sin(a), 0.0}, 0.93, 0.0, 0.02});
    points.push_back(formation::controlled_point(neighbors.back().pose, 0.93, 0.0, params.lookahead));
  }
  const formation::SafetySelf self{{0.0, 0.0, 0.0}, 0.02, 0.3, 0.5, 2.5};
  for (auto _ : state) {
    const formation::ControlledPoint own = formation::controlled_point(self.pose, 0.93, 0.02, params.lookahead);
    bool all = true;
    for (std::size_t k = 0; k < count && all; ++k) {
      all = formation::keeps_clear_of(self, own, neighbors[k], points[k], 0.05, 0.2, params);
    }
    benchmark::DoNotOptimize(all);
  }
}
BENCHMARK(BM_SafetyScreen)->Arg(0)->Arg(8)->Arg(32);

}  // namespace

BENCHMARK_MAIN();
