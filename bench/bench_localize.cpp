// `formation localize`'s replay on 10^6 ranges: the robots' Localizer range by range (ekf.update ranges) with
// a bias per tag and anchor and Huber weights, 8 anchors, one tag (11 states) or three (27 states), no
// odometry (a position random walk), 100 rounds a second as in the real data set. Items are ranges.
// Built, not run, by the tests.

#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <random>
#include <vector>

#include "formation/localization/replay.hpp"

namespace {

constexpr std::size_t kRanges = 1'000'000;

formation::UwbParams uwb(std::size_t tags) {
  formation::UwbParams p;
  p.anchors = {{-3.4, 3.0, 1.0}, {0.0, 3.0, 1.0},  {3.6, 3.0, 1.0},   {3.6, 0.0, 1.0},
               {3.6, -3.0, 1.0}, {0.0, -3.0, 1.0}, {-3.5, -3.0, 1.0}, {-3.5, 0.0, 1.0}};
  p.tags = {{-0.07, -0.14, 0.97}, {-0.08, 0.14, 0.97}, {0.2, 0.15, 0.97}};
  p.tags.resize(tags);
  p.range_noise_std = 0.12;
  p.estimate_bias = true;
  p.bias_walk_std = 0.01;
  return p;
}

formation::EkfParams ekf() {
  formation::EkfParams p;
  p.update = formation::UwbUpdate::ranges;
  p.initial_position_std = 10.0;
  p.position_walk_std = 0.3;
  p.heading_walk_std = 0.2;
  return p;
}

// A body on a 2 m circle at 0.23 m/s; ranges biased by 0.1–0.24 m with Gaussian noise and a 5 % NLOS tail.
std::vector<formation::TimedRange> log(const formation::UwbParams& p) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::exponential_distribution<double> nlos(1.0 / 0.3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<formation::TimedRange> out;
  out.reserve(kRanges);
  const std::size_t per_round = p.tags.size() * p.anchors.size();
  for (std::size_t round = 0; out.size() < kRanges; ++round) {
    const double t = 0.01 * static_cast<double>(round);
    const double angle = 0.115 * t;
    const Eigen::Vector2d centre(2.0 * std::cos(angle), 2.0 * std::sin(angle));
    const double heading = angle + M_PI / 2.0;
    for (std::size_t k = 0; k < per_round && out.size() < kRanges; ++k) {
      const std::size_t tag = k / p.anchors.size();
      const std::size_t a = k % p.anchors.size();
      const Eigen::Vector3d& b = p.tags[tag];
      const Eigen::Vector3d world(centre.x() + std::cos(heading) * b.x() - std::sin(heading) * b.y(),
                                  centre.y() + std::sin(heading) * b.x() + std::cos(heading) * b.y(), b.z());
      const double bias = 0.1 + 0.02 * static_cast<double>(a);
      const double tail = u(rng) < 0.05 ? nlos(rng) : 0.0;
      out.push_back({t, a, tag, (world - p.anchors[a]).norm() + bias + tail + noise(rng)});
    }
  }
  return out;
}

void BM_Localize(benchmark::State& state) {
  const formation::UwbParams p = uwb(static_cast<std::size_t>(state.range(0)));
  const std::vector<formation::TimedRange> ranges = log(p);
  for (auto _ : state) {
    const formation::ReplayResult result = formation::replay_log(p, ekf(), 0.5, {0.0, 0.0, 0.0}, ranges, {});
    benchmark::DoNotOptimize(result.estimates.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kRanges));
}
BENCHMARK(BM_Localize)->ArgName("tags")->Arg(1)->Arg(3)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
