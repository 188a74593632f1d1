#include "formation/core/proximity.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "support/expect_parameter_error.hpp"

namespace formation {
namespace {

using Points = std::vector<Eigen::Vector2d>;
using test_support::expect_parameter_error;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// The references: every pair, the distance written out as PointPair documents it.
double brute_distance(const Points& p, std::size_t a, std::size_t b) {
  return std::hypot(p[a].x() - p[b].x(), p[a].y() - p[b].y());
}

double brute_min_distance(const Points& p) {
  double best = kInf;
  for (std::size_t a = 0; a < p.size(); ++a) {
    for (std::size_t b = a + 1; b < p.size(); ++b) {
      const double d = brute_distance(p, a, b);
      if (d < best) best = d;  // NaN (a non-finite point) never wins
    }
  }
  return best;
}

std::vector<PointPair> brute_pairs(const Points& p, double radius) {
  std::vector<PointPair> pairs;
  for (std::size_t a = 0; a < p.size(); ++a) {
    for (std::size_t b = a + 1; b < p.size(); ++b) {
      const double d = brute_distance(p, a, b);
      if (d <= radius) pairs.push_back({a, b, d});
    }
  }
  return pairs;
}

// Same pairs, same order, bitwise the same distances; reports the first difference only.
void expect_same_pairs(const std::vector<PointPair>& actual, const std::vector<PointPair>& expected,
                       const std::string& context) {
  EXPECT_EQ(actual.size(), expected.size()) << context;
  for (std::size_t k = 0; k < std::min(actual.size(), expected.size()); ++k) {
    const PointPair& x = actual[k];
    const PointPair& y = expected[k];
    if (x.a != y.a || x.b != y.b || x.distance != y.distance) {
      ADD_FAILURE() << context << ": pair " << k << " is (" << x.a << ", " << x.b << ", " << x.distance
                    << "), expected (" << y.a << ", " << y.b << ", " << y.distance << ")";
      return;
    }
  }
}

Points uniform_cloud(std::mt19937_64& rng, std::size_t n, double side) {
  std::uniform_real_distribution<double> coordinate(0.0, side);
  Points points(n);
  for (Eigen::Vector2d& p : points) p = {coordinate(rng), coordinate(rng)};
  return points;
}

// Tight clusters, so that many pairs share a cell and some points nearly coincide.
Points clustered_cloud(std::mt19937_64& rng, std::size_t n, double side, double spread) {
  std::uniform_real_distribution<double> centre(0.0, side);
  std::normal_distribution<double> offset(0.0, spread);
  Points centres(1 + n / 20);
  for (Eigen::Vector2d& c : centres) c = {centre(rng), centre(rng)};
  std::uniform_int_distribution<std::size_t> pick(0, centres.size() - 1);
  Points points(n);
  for (Eigen::Vector2d& p : points) p = centres[pick(rng)] + Eigen::Vector2d(offset(rng), offset(rng));
  return points;
}

// A rows × columns lattice of `spacing`, rotated by `angle` about the origin and moved by `offset`: many pairs
// lie at the spacing up to a rounding, on either side of a radius equal to it.
Points rotated_lattice(int rows, int columns, double spacing, double angle, const Eigen::Vector2d& offset) {
  const Eigen::Vector2d u(std::cos(angle), std::sin(angle));
  const Eigen::Vector2d v(-u.y(), u.x());
  Points points;
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < columns; ++j) points.push_back(offset + spacing * (i * u + j * v));
  }
  return points;
}

TEST(MinPairDistance, MatchesBruteForceOnRandomClouds) {
  std::mt19937_64 rng(11);
  for (const std::size_t n : {0, 1, 2, 50, 500}) {
    for (int trial = 0; trial < 5; ++trial) {
      const Points uniform = uniform_cloud(rng, n, 100.0);
      EXPECT_EQ(min_pair_distance(uniform), brute_min_distance(uniform)) << n << " points, trial " << trial;
      const Points clustered = clustered_cloud(rng, n, 100.0, 0.01);
      EXPECT_EQ(min_pair_distance(clustered), brute_min_distance(clustered)) << n << " points, trial " << trial;
    }
  }
  EXPECT_EQ(min_pair_distance({}), kInf);
  EXPECT_EQ(min_pair_distance({{1.0, 2.0}}), kInf);
}

TEST(MinPairDistance, MatchesBruteForceOnCollinearPoints) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> coordinate(-50.0, 50.0);
  for (int trial = 0; trial < 10; ++trial) {
    Points same_x;
    Points same_y;
    for (int i = 0; i < 300; ++i) {
      const double t = coordinate(rng);
      same_x.emplace_back(3.25, t);
      same_y.emplace_back(t, -7.5);
    }
    EXPECT_EQ(min_pair_distance(same_x), brute_min_distance(same_x)) << "trial " << trial;
    EXPECT_EQ(min_pair_distance(same_y), brute_min_distance(same_y)) << "trial " << trial;
  }
}

TEST(MinPairDistance, DuplicatesGiveZero) {
  std::mt19937_64 rng(13);
  Points points = uniform_cloud(rng, 200, 10.0);
  points.push_back(points[17]);
  EXPECT_EQ(min_pair_distance(points), 0.0);
  EXPECT_EQ(min_pair_distance(Points(100, Eigen::Vector2d(4.0, -2.0))), 0.0);
}

TEST(MinPairDistance, MatchesBruteForceAtHugeCoordinates) {
  std::mt19937_64 rng(14);
  for (int trial = 0; trial < 10; ++trial) {
    Points points = uniform_cloud(rng, 400, 1.0);
    for (Eigen::Vector2d& p : points) p += Eigen::Vector2d(1e6, -1e6);
    EXPECT_EQ(min_pair_distance(points), brute_min_distance(points)) << "trial " << trial;
    const Points spread = uniform_cloud(rng, 400, 2e6);
    EXPECT_EQ(min_pair_distance(spread), brute_min_distance(spread)) << "trial " << trial;
  }
}

TEST(MinPairDistance, IgnoresNonFinitePoints) {
  Points points = {{0.0, 0.0}, {kNaN, 0.0}, {3.0, 4.0}, {0.0, kInf}, {-kInf, kNaN}};
  EXPECT_EQ(min_pair_distance(points), 5.0);
  EXPECT_EQ(min_pair_distance({{kNaN, kNaN}, {kNaN, kNaN}, {1.0, 1.0}}), kInf);
}

TEST(PairsWithin, MatchesBruteForceForRandomRadiiAndClouds) {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> log_radius(std::log(0.01), std::log(50.0));
  for (const std::size_t n : {0, 1, 2, 50, 400}) {
    for (int trial = 0; trial < 8; ++trial) {
      const double radius = std::exp(log_radius(rng));
      const std::string context = std::to_string(n) + " points, radius " + std::to_string(radius);
      const Points uniform = uniform_cloud(rng, n, 100.0);
      expect_same_pairs(pairs_within(uniform, radius), brute_pairs(uniform, radius), "uniform, " + context);
      const Points clustered = clustered_cloud(rng, n, 100.0, 0.5);
      expect_same_pairs(pairs_within(clustered, radius), brute_pairs(clustered, radius), "clustered, " + context);
    }
  }
}

TEST(PairsWithin, MatchesBruteForceOnALatticeAtExactlyTheRadius) {
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> angle(0.0, std::numbers::pi / 2.0);
  std::uniform_real_distribution<double> shift(-1e6, 1e6);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector2d offset =
        trial < 10 ? Eigen::Vector2d(shift(rng) * 1e-6, shift(rng) * 1e-6) : Eigen::Vector2d(shift(rng), shift(rng));
    for (const double spacing : {3.0, 0.1, 0.7}) {
      const Points lattice = rotated_lattice(15, 15, spacing, trial == 0 ? 0.0 : angle(rng), offset);
      expect_same_pairs(pairs_within(lattice, spacing), brute_pairs(lattice, spacing),
                        "trial " + std::to_string(trial) + ", spacing " + std::to_string(spacing));
    }
  }
}

TEST(PairsWithin, MatchesBruteForceAtExactlyTheRadiusAcrossZero) {
  // x − (−tiny) rounds to x: a pair whose computed distance is the radius though its exact one is a hair more,
  // in cells −1 and 1 of a grid of cell exactly `radius`.
  const double denormal = std::numeric_limits<double>::denorm_min();
  for (const double radius : {0.1, 0.7, 3.0, 1e-3}) {
    Points points;
    for (const double tiny : {1e-20, radius * 1e-17, 1e-300, denormal}) {
      for (const double far : {radius, std::nextafter(radius, 0.0), std::nextafter(radius, 1.0)}) {
        points.insert(points.end(), {{-tiny, 0.0}, {far, 0.0}, {0.0, -tiny}, {0.0, far}, {-tiny, -tiny}, {far, far}});
      }
    }
    expect_same_pairs(pairs_within(points, radius), brute_pairs(points, radius), "radius " + std::to_string(radius));
    NeighborPairs neighbours(0.1 * radius);
    std::vector<PointPair> out;
    neighbours.within(points, radius, out);
    expect_same_pairs(out, brute_pairs(points, radius), "NeighborPairs, radius " + std::to_string(radius));
  }
}

TEST(PairsWithin, CollinearAndCoincidentPoints) {
  Points line;
  for (int i = 0; i < 200; ++i) line.emplace_back(0.1 * i, 2.0);
  expect_same_pairs(pairs_within(line, 0.25), brute_pairs(line, 0.25), "same y");
  for (Eigen::Vector2d& p : line) p = {p.y(), p.x()};
  expect_same_pairs(pairs_within(line, 0.25), brute_pairs(line, 0.25), "same x");

  const Points spot(60, Eigen::Vector2d(-3.0, 8.0));
  const std::vector<PointPair> pairs = pairs_within(spot, 1e-3);
  EXPECT_EQ(pairs.size(), 60u * 59u / 2u);
  expect_same_pairs(pairs, brute_pairs(spot, 1e-3), "one spot");
}

TEST(PairsWithin, SpreadOverTenKilometres) {
  std::mt19937_64 rng(23);
  for (const double radius : {0.5, 5.0, 200.0}) {
    Points points = uniform_cloud(rng, 1500, 10000.0);
    for (Eigen::Vector2d& p : points) p -= Eigen::Vector2d(5000.0, 5000.0);
    expect_same_pairs(pairs_within(points, radius), brute_pairs(points, radius), "radius " + std::to_string(radius));
  }
}

TEST(PairsWithin, AnInvalidRadiusGivesNoPairs) {
  const Points points(10, Eigen::Vector2d(1.0, 1.0));
  for (const double radius : {0.0, -1.0, kNaN, kInf, -kInf}) {
    EXPECT_TRUE(pairs_within(points, radius).empty()) << radius;
  }
}

TEST(PairsWithin, NonFiniteAndExtremePointsNeitherCrashNorPair) {
  const double big = std::numeric_limits<double>::max();
  const Points points = {{0.0, 0.0},     {kNaN, 0.0},      {1e-300, 0.0},    {kInf, kInf},
                         {1e300, 1e300}, {1e300, 1e300},   {-big, big},      {big, big},
                         {0.0, kNaN},    {2e-300, 1e-300}, {-1e300, -1e300}, {std::nextafter(1e300, 2e300), 1e300}};
  for (const double radius : {1e-300, 1e-10, 1.0, 1e300, big}) {
    const std::vector<PointPair> pairs = pairs_within(points, radius);
    expect_same_pairs(pairs, brute_pairs(points, radius), "radius " + std::to_string(radius));
    for (const PointPair& pair : pairs) {
      EXPECT_TRUE(std::isfinite(points[pair.a].x()) && std::isfinite(points[pair.a].y()));
      EXPECT_TRUE(std::isfinite(points[pair.b].x()) && std::isfinite(points[pair.b].y()));
    }
  }
}

// One seeded random walk of 300 points over 200 steps, each point moving up to `max_step` a step, with the radius
// changing every 25 steps (shrinking and growing); checks every step against brute force, returns rebuilds().
std::size_t checked_random_walk(std::uint64_t seed, double radius, double max_step, double margin) {
  constexpr int kSteps = 200;
  std::mt19937_64 rng(seed);
  Points points = uniform_cloud(rng, 300, 20.0);
  std::uniform_real_distribution<double> heading(-std::numbers::pi, std::numbers::pi);
  std::uniform_real_distribution<double> length(0.0, max_step);
  const std::vector<double> radius_scale = {1.0, 0.5, 1.5, 0.8, 1.2, 1.0, 0.3, 1.6};
  NeighborPairs neighbours(margin);
  std::vector<PointPair> out;
  for (int step = 0; step < kSteps; ++step) {
    const double r = radius * radius_scale[static_cast<std::size_t>(step / 25) % radius_scale.size()];
    neighbours.within(points, r, out);
    expect_same_pairs(out, brute_pairs(points, r), "seed " + std::to_string(seed) + ", step " + std::to_string(step));
    if (::testing::Test::HasFailure()) break;
    for (Eigen::Vector2d& p : points) {
      const double h = heading(rng);
      p += length(rng) * Eigen::Vector2d(std::cos(h), std::sin(h));
    }
  }
  return neighbours.rebuilds();
}

TEST(NeighborPairs, MatchesBruteForceAtEveryStepOfARandomWalk) {
  constexpr double kRadius = 1.0;
  std::uint64_t seed = 31;
  for (const double max_step : {kRadius / 300.0, kRadius / 30.0, kRadius / 3.0}) {
    for (const double margin : {0.05, 0.3, 1.0}) {
      SCOPED_TRACE("max_step " + std::to_string(max_step) + ", margin " + std::to_string(margin));
      static_cast<void>(checked_random_walk(++seed, kRadius, max_step, margin));
    }
  }
}

TEST(NeighborPairs, SmallStepsRebuildRarely) {
  // Random steps of up to 0.01 take the farthest of 300 points to margin / 2 = 0.15 in about a hundred steps.
  const std::size_t rebuilds = checked_random_walk(41, 1.0, 0.01, 0.3);
  EXPECT_LT(rebuilds, 200u / 4u);
  EXPECT_GE(rebuilds, 3u);  // the first call, and the radius grows past every earlier one twice
}

TEST(NeighborPairs, StepsBeyondTheMarginRebuildEveryStep) {
  // Some point of 300 moving up to radius / 3 a step always moves more than margin / 2 = 0.025.
  EXPECT_EQ(checked_random_walk(42, 1.0, 1.0 / 3.0, 0.05), 200u);
}

TEST(NeighborPairs, MatchesBruteForceOnAMovingLatticeAtExactlyTheRadius) {
  // The benchmark's case in small: a formation on a 3 m lattice turning and moving at 1 m/s, dt = 0.01 s.
  constexpr double kSpacing = 3.0;
  NeighborPairs neighbours(0.5);
  std::vector<PointPair> out;
  for (int step = 0; step < 300; ++step) {
    const double t = 0.01 * step;
    const Points points = rotated_lattice(12, 12, kSpacing, 0.01 * t, Eigen::Vector2d(1e4 + t, -2e4));
    neighbours.within(points, kSpacing, out);
    expect_same_pairs(out, brute_pairs(points, kSpacing), "step " + std::to_string(step));
    if (HasFailure()) break;
  }
  EXPECT_LT(neighbours.rebuilds(), 300u / 10u);
}

TEST(NeighborPairs, RebuildsWhenTheCountChangesOrTheRadiusGrows) {
  std::mt19937_64 rng(51);
  Points points = uniform_cloud(rng, 100, 10.0);
  NeighborPairs neighbours(0.5);
  std::vector<PointPair> out;
  neighbours.within(points, 1.0, out);
  EXPECT_EQ(neighbours.rebuilds(), 1u);
  neighbours.within(points, 0.5, out);  // smaller: the list still holds every pair
  expect_same_pairs(out, brute_pairs(points, 0.5), "shrunk");
  neighbours.within(points, 1.0, out);
  EXPECT_EQ(neighbours.rebuilds(), 1u);
  neighbours.within(points, 1.2, out);
  EXPECT_EQ(neighbours.rebuilds(), 2u);
  expect_same_pairs(out, brute_pairs(points, 1.2), "grown");
  points.pop_back();
  neighbours.within(points, 1.2, out);
  EXPECT_EQ(neighbours.rebuilds(), 3u);
  expect_same_pairs(out, brute_pairs(points, 1.2), "one point fewer");
  neighbours.within(points, 0.0, out);  // radius 0: only coincident points
  EXPECT_TRUE(out.empty());
  points.push_back(points[3]);
  neighbours.within(points, 0.0, out);
  expect_same_pairs(out, brute_pairs(points, 0.0), "a duplicate at radius 0");
  EXPECT_EQ(out.size(), 1u);
  EXPECT_EQ(neighbours.rebuilds(), 4u);

  // Moved, the list goes along.
  NeighborPairs moved = std::move(neighbours);
  moved.within(points, 0.0, out);
  EXPECT_EQ(moved.rebuilds(), 4u);
  neighbours = NeighborPairs(0.5);
  neighbours.within(points, 1.0, out);
  expect_same_pairs(out, brute_pairs(points, 1.0), "after a move");
}

TEST(NeighborPairs, RefusesAMarginThatIsNotPositiveAndFinite) {
  expect_parameter_error([] { NeighborPairs{0.0}; }, "NeighborPairs margin", "0", "must be greater than 0");
  expect_parameter_error([] { NeighborPairs{-1.0}; }, "NeighborPairs margin", "-1", "must be greater than 0");
  expect_parameter_error([] { NeighborPairs{kNaN}; }, "NeighborPairs margin", "nan", "not a finite number");
  expect_parameter_error([] { NeighborPairs{kInf}; }, "NeighborPairs margin", "inf", "not a finite number");
  EXPECT_THROW(NeighborPairs{0.0}, std::invalid_argument);
  EXPECT_NO_THROW(NeighborPairs{1e-9});
}

TEST(NeighborPairs, ANaNRadiusOrPointGivesNoPairWithIt) {
  std::mt19937_64 rng(61);
  Points points = uniform_cloud(rng, 200, 10.0);
  NeighborPairs neighbours(0.2);
  std::vector<PointPair> out = {{1, 2, 3.0}};
  for (const double radius : {kNaN, -1.0, kInf}) {
    neighbours.within(points, radius, out);
    EXPECT_TRUE(out.empty()) << radius;
  }
  EXPECT_EQ(neighbours.rebuilds(), 0u);

  // A point that turns NaN (or infinite) mid-run drops out of every pair, and comes back when it is finite again.
  const Eigen::Vector2d kept = points[5];
  for (int step = 0; step < 12; ++step) {
    if (step == 2) points[5] = {kNaN, kept.y()};
    if (step == 4) points[5] = {kInf, kNaN};
    if (step == 6) points[7] = {-kInf, 0.0};
    if (step == 8) points[5] = kept + Eigen::Vector2d(0.05, 0.0);  // back near its last finite anchor
    if (step == 10) points[5] = points[9];                         // and somewhere else entirely
    neighbours.within(points, 1.0, out);
    expect_same_pairs(out, brute_pairs(points, 1.0), "step " + std::to_string(step));
    const auto has = [](const PointPair& pair, std::size_t i) { return pair.a == i || pair.b == i; };
    for (const PointPair& pair : out) {
      EXPECT_FALSE(step >= 2 && step < 8 && has(pair, 5)) << "step " << step;
      EXPECT_FALSE(step >= 6 && has(pair, 7)) << "step " << step;
    }
  }
}

}  // namespace
}  // namespace formation
