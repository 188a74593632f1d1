// The safety filter's cost per robot-step: a robot driving through a ring of neighbours, 0, 8 and 32 of
// them, about half of whose constraints bind.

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

}  // namespace

BENCHMARK_MAIN();
