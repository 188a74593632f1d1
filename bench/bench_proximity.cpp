// Pairs closer than 3 m in a 100 × 100 formation on a 3 m lattice that moves at 1 m/s and turns, one step of
// dt = 0.01 s per iteration: NeighborPairs (a Verlet list, by margin in mm) against pairs_within every step.
// Items are points per step. Built, not run, by the tests.

#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "formation/core/proximity.hpp"

namespace {

constexpr int kSide = 100;
constexpr double kSpacing = 3.0;     // m
constexpr double kRadius = 3.0;      // m: the lattice's neighbours, at the radius up to a rounding
constexpr double kDt = 0.01;         // s
constexpr double kSpeed = 1.0;       // m/s along x
constexpr double kTurnRate = 0.002;  // rad/s about the centre: the corners, 212 m out, move at 0.42 m/s more

// The formation rigidly turned and carried along, one step further at each call.
class MovingFormation {
 public:
  MovingFormation() {
    const double centre = 0.5 * (kSide - 1) * kSpacing;
    for (int i = 0; i < kSide; ++i) {
      for (int j = 0; j < kSide; ++j) body_.emplace_back(i * kSpacing - centre, j * kSpacing - centre);
    }
    positions_ = body_;
  }

  const std::vector<Eigen::Vector2d>& step() {
    const double t = static_cast<double>(++steps_) * kDt;
    const double angle = kTurnRate * t;
    const double c = std::cos(angle);
    const double s = std::sin(angle);
    for (std::size_t i = 0; i < body_.size(); ++i) {
      const Eigen::Vector2d& b = body_[i];
      positions_[i] = {c * b.x() - s * b.y() + kSpeed * t, s * b.x() + c * b.y()};
    }
    return positions_;
  }

  [[nodiscard]] std::int64_t points() const { return static_cast<std::int64_t>(body_.size()); }

 private:
  std::vector<Eigen::Vector2d> body_;
  std::vector<Eigen::Vector2d> positions_;
  std::int64_t steps_{0};
};

void BM_NeighborPairsWithin(benchmark::State& state) {
  MovingFormation formation;
  formation::NeighborPairs neighbours(static_cast<double>(state.range(0)) * 1e-3);
  std::vector<formation::PointPair> pairs;
  neighbours.within(formation.step(), kRadius, pairs);  // warm: the first list and `pairs`' capacity
  const std::size_t warm_rebuilds = neighbours.rebuilds();
  for (auto _ : state) {
    state.PauseTiming();
    const std::vector<Eigen::Vector2d>& points = formation.step();
    state.ResumeTiming();
    neighbours.within(points, kRadius, pairs);
    benchmark::DoNotOptimize(pairs.data());
  }
  state.SetItemsProcessed(state.iterations() * formation.points());
  state.counters["pairs"] = static_cast<double>(pairs.size());
  state.counters["rebuilds"] = static_cast<double>(neighbours.rebuilds() - warm_rebuilds);
  state.counters["steps_per_rebuild"] =
      static_cast<double>(state.iterations()) / static_cast<double>(neighbours.rebuilds() - warm_rebuilds + 1);
}
BENCHMARK(BM_NeighborPairsWithin)->ArgName("margin_mm")->Arg(100)->Arg(300)->Arg(1000)->Unit(benchmark::kMicrosecond);

void BM_PairsWithinEveryStep(benchmark::State& state) {
  MovingFormation formation;
  std::size_t pairs = 0;
  for (auto _ : state) {
    state.PauseTiming();
    const std::vector<Eigen::Vector2d>& points = formation.step();
    state.ResumeTiming();
    const std::vector<formation::PointPair> found = formation::pairs_within(points, kRadius);
    pairs = found.size();
    benchmark::DoNotOptimize(found.data());
  }
  state.SetItemsProcessed(state.iterations() * formation.points());
  state.counters["pairs"] = static_cast<double>(pairs);
}
BENCHMARK(BM_PairsWithinEveryStep)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
