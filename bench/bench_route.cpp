// `leader.path: auto`: the route for a triangle (side 3 m, footprint 3.5 m) across a field of N obstacles,
// circles and squares alternately on a jittered 25 m lattice (a fixed LCG: the same field every run), from
// one corner to the opposite one. BM_AutoRoute is the search and the repair (plan_route), BM_AutoPath also
// the legs of the path (leader_path), BM_AutoPlan the whole plan. Built, not run, by the tests.

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "formation/planning/plan.hpp"
#include "formation/planning/route.hpp"

namespace {

using formation::PlanningParams;

PlanningParams field(std::size_t count) {
  PlanningParams params;
  params.formation.side = 3.0;
  params.robot.clearance = 0.2;
  params.leader.path = formation::PathKind::automatic;
  params.leader.time_scaling = formation::TimeScaling::automatic;
  const auto side = static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(count))));
  constexpr double kCell = 25.0;
  std::uint64_t bits = 20261224;
  const auto uniform = [&bits] {
    bits = bits * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(bits >> 11) * 0x1.0p-53;
  };
  for (std::size_t i = 0; i < count; ++i) {
    const Eigen::Vector2d c(kCell * static_cast<double>(i % side) + 10.0 * (uniform() - 0.5),
                            kCell * static_cast<double>(i / side) + 10.0 * (uniform() - 0.5));
    const double size = 0.5 + 2.0 * uniform();
    if (i % 2 == 0) {
      params.obstacles.obstacles.push_back(formation::Obstacle::circle(c, size));
    } else {
      const double h = size / std::sqrt(2.0);
      params.obstacles.obstacles.push_back(formation::Obstacle::polygon(
          {c + Eigen::Vector2d(-h, -h), c + Eigen::Vector2d(h, -h), c + Eigen::Vector2d(h, h), c + Eigen::Vector2d(-h, h)}));
    }
  }
  const double far = kCell * static_cast<double>(side - 1) + 0.5 * kCell;
  params.leader.start = {-0.5 * kCell, -0.5 * kCell, 0.0};
  params.leader.goal = {far, far, 0.0};
  return params;
}

void BM_AutoRoute(benchmark::State& state) {
  const PlanningParams params = field(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    const formation::Route route = formation::plan_route(params);
    if (route.status != formation::RouteStatus::found) state.SkipWithError(route.reason.c_str());
    benchmark::DoNotOptimize(route.waypoints.data());
  }
}
BENCHMARK(BM_AutoRoute)->Arg(10)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

void BM_AutoPath(benchmark::State& state) {
  const PlanningParams params = field(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    const formation::Path path = formation::leader_path(params);
    benchmark::DoNotOptimize(path.segments().data());
  }
}
BENCHMARK(BM_AutoPath)->Arg(10)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

void BM_AutoPlan(benchmark::State& state) {
  const PlanningParams params = field(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    const formation::Plan plan = formation::make_plan(params);
    benchmark::DoNotOptimize(plan.times.size());
  }
}
BENCHMARK(BM_AutoPlan)->Arg(10)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
