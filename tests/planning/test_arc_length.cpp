// Arc length (paper eq 4) and its inverse, against closed forms (a straight line, the parabola y = x²)
// and a brute-force polyline sum, Richardson-extrapolated, on random cubic paths.

#include "formation/planning/arc_length.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "formation/core/angles.hpp"
#include "formation/planning/path.hpp"
#include "support/seeded_trials.hpp"

namespace formation {
namespace {

constexpr std::uint64_t kSeed = 4242;
constexpr int kRandomPaths = 20;
constexpr double kClosedFormTolerance = 1e-12;        // relative, against exact lengths
constexpr double kPolylineTolerance = 1e-9;           // relative, against the extrapolated polyline
constexpr double kInverseParameterTolerance = 1e-10;  // |u(s(u)) − u|
constexpr double kInverseLengthTolerance = 1e-9;      // |s(u(s)) − s| in m (lengths up to ~1000 m)
constexpr int kPolylineChords = 4096;                 // and twice that, for the extrapolation

// Length of y = x² from 0 to a.
double parabola_length(double a) { return 0.5 * a * std::sqrt(1.0 + 4.0 * a * a) + 0.25 * std::asinh(2.0 * a); }

// p(u) = (a·u, a²·u²) for u ∈ [0, 1]: the parabola y = x² from x = 0 to x = a.
PolynomialSegment parabola_segment(double a) {
  PolynomialSegment segment;
  segment.coefficients[1] = {a, 0.0};
  segment.coefficients[2] = {0.0, a * a};
  return segment;
}

PolynomialSegment line_segment(const Eigen::Vector2d& from, const Eigen::Vector2d& to) {
  PolynomialSegment segment;
  segment.coefficients[0] = from;
  segment.coefficients[1] = to - from;
  return segment;
}

// Sum of chords of the path between parameters u0 and u1, `chords` of them of equal parameter step.
// Single-segment paths only; the points are the segment's polynomial evaluated directly.
double polyline_length(const Path& path, double u0, double u1, int chords) {
  const PolynomialSegment& segment = path.segments().front();
  double sum = 0.0;
  Eigen::Vector2d previous = segment.derivative(u0, 0);
  for (int i = 1; i <= chords; ++i) {
    const Eigen::Vector2d next = segment.derivative(u0 + (u1 - u0) * i / chords, 0);
    sum += (next - previous).norm();
    previous = next;
  }
  return sum;
}

// The chord sum's error is c₂/N² + c₄/N⁴ + …; one Richardson step removes the N⁻² term.
double extrapolated_polyline_length(const Path& path, double u0, double u1) {
  const double coarse = polyline_length(path, u0, u1, kPolylineChords);
  const double fine = polyline_length(path, u0, u1, 2 * kPolylineChords);
  return (4.0 * fine - coarse) / 3.0;
}

Path random_cubic(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> coordinate(-50.0, 50.0);
  std::uniform_real_distribution<double> distance(5.0, 150.0);
  std::uniform_real_distribution<double> deviation(-deg_to_rad(70.0), deg_to_rad(70.0));
  std::bernoulli_distribution plus_x(0.5);
  const double sigma = plus_x(rng) ? 1.0 : -1.0;
  const double base = sigma > 0.0 ? 0.0 : std::numbers::pi;
  const Pose2 start{coordinate(rng), coordinate(rng), base + deviation(rng)};
  const Pose2 goal{start.x + sigma * distance(rng), coordinate(rng), base + deviation(rng)};
  return make_cubic_path(start, goal);
}

TEST(ArcLength, StraightLineIsExact) {
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> coordinate(-100.0, 100.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector2d from(coordinate(rng), coordinate(rng));
    const Eigen::Vector2d to(coordinate(rng), coordinate(rng));
    const ArcLengthTable table(Path(PathKind::hermite, {line_segment(from, to)}));
    const double length = (to - from).norm();
    EXPECT_NEAR(table.length(), length, kClosedFormTolerance * length);
    for (int i = 0; i < 10; ++i) {
      const double u = unit(rng);
      EXPECT_NEAR(table.arc_length_at(u), u * length, kClosedFormTolerance * length);
      EXPECT_NEAR(table.parameter_at(u * length), u, kInverseParameterTolerance);
    }
  }
}

TEST(ArcLength, ParabolaMatchesClosedForm) {
  for (const double a : {0.1, 0.5, 1.0, 3.0, 10.0, 30.0}) {
    const ArcLengthTable table(Path(PathKind::hermite, {parabola_segment(a)}));
    EXPECT_NEAR(table.length(), parabola_length(a), kClosedFormTolerance * parabola_length(a)) << "a = " << a;
    // Part way along: x = a·u, so the arc length to u is the closed form at a·u.
    for (const double u : {0.1, 0.25, 0.5, 0.9}) {
      EXPECT_NEAR(table.arc_length_at(u), parabola_length(a * u), kClosedFormTolerance * parabola_length(a))
          << "a = " << a << " u = " << u;
    }
    EXPECT_NEAR(gauss_legendre_length(table.path(), 0.0, 1.0), parabola_length(a),
                // a single 16-point rule over the whole parabola is still accurate for moderate a
                (a <= 3.0 ? 1e-6 : 1e-2) * parabola_length(a));
  }
}

TEST(ArcLength, CubicPathsMatchBruteForcePolyline) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  test_support::for_seeded_trials(kSeed + 1, kRandomPaths, [&](std::mt19937_64& rng, int trial) {
    const Path path = random_cubic(rng);
    const ArcLengthTable table(path);
    const double reference = extrapolated_polyline_length(path, 0.0, 1.0);
    EXPECT_NEAR(table.length(), reference, kPolylineTolerance * reference) << "trial " << trial;
    const double u = unit(rng);
    const double partial = extrapolated_polyline_length(path, 0.0, u);
    EXPECT_NEAR(table.arc_length_at(u), partial, kPolylineTolerance * reference) << "trial " << trial << " u " << u;
    // Never shorter than the straight line between the poses.
    const double chord = (path.evaluate(1.0).position - path.evaluate(0.0).position).norm();
    EXPECT_GE(table.length(), chord * (1.0 - 1e-15));
  });
}

TEST(ArcLength, MultiSegmentPathAddsSegments) {
  // A 3-4-5 line, then the parabola y = x² moved to the line's end.
  const Eigen::Vector2d corner(3.0, 4.0);
  PolynomialSegment parabola = parabola_segment(2.0);
  parabola.coefficients[0] = corner;
  const ArcLengthTable table(Path(PathKind::hermite, {line_segment({0.0, 0.0}, corner), parabola}), 16);
  EXPECT_NEAR(table.length(), 5.0 + parabola_length(2.0), kClosedFormTolerance * table.length());
  EXPECT_NEAR(table.arc_length_at(1.0), 5.0, kClosedFormTolerance * 5.0);
  EXPECT_NEAR(table.arc_length_at(1.5), 5.0 + parabola_length(1.0), kClosedFormTolerance * table.length());
  EXPECT_NEAR(table.parameter_at(5.0 + parabola_length(1.0)), 1.5, kInverseParameterTolerance);
  EXPECT_NEAR(table.parameter_at(2.5), 0.5, kInverseParameterTolerance);
}

TEST(ArcLength, InverseMapRoundTrips) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  test_support::for_seeded_trials(kSeed + 2, kRandomPaths, [&](std::mt19937_64& rng, int trial) {
    const Path path = random_cubic(rng);
    const ArcLengthTable table(path);
    for (int i = 0; i < 25; ++i) {
      const double u = unit(rng);
      EXPECT_NEAR(table.parameter_at(table.arc_length_at(u)), u, kInverseParameterTolerance)
          << "trial " << trial << " u " << u;
      const double s = unit(rng) * table.length();
      EXPECT_NEAR(table.arc_length_at(table.parameter_at(s)), s, kInverseLengthTolerance)
          << "trial " << trial << " s " << s;
    }
    // The knots of the internal table and the ends are hit exactly too.
    EXPECT_NEAR(table.parameter_at(table.arc_length_at(0.5)), 0.5, kInverseParameterTolerance);
    EXPECT_EQ(table.arc_length_at(0.0), 0.0);
    EXPECT_EQ(table.parameter_at(0.0), 0.0);
    EXPECT_EQ(table.parameter_at(table.length()), 1.0);
  });
}

TEST(ArcLength, ClampsOutsideThePath) {
  const ArcLengthTable table(Path(PathKind::hermite, {line_segment({0.0, 0.0}, {10.0, 0.0})}));
  EXPECT_EQ(table.parameter_at(-1.0), 0.0);
  EXPECT_EQ(table.parameter_at(11.0), 1.0);
  EXPECT_EQ(table.arc_length_at(-0.5), 0.0);
  EXPECT_NEAR(table.arc_length_at(1.5), 10.0, 1e-12);
}

TEST(ArcLength, IsMonotoneAndItsRateIsTheSpeed) {
  std::mt19937_64 rng(kSeed + 3);
  constexpr double kStep = 1e-4;
  for (int trial = 0; trial < 5; ++trial) {
    const Path path = random_cubic(rng);
    const ArcLengthTable table(path);
    double previous = -1.0;
    for (int i = 0; i <= 200; ++i) {
      const double u = i / 200.0;
      const double s = table.arc_length_at(u);
      EXPECT_GT(s, previous);
      previous = s;
      if (i > 0 && i < 200) {
        const double rate = (table.arc_length_at(u + kStep) - table.arc_length_at(u - kStep)) / (2.0 * kStep);
        const double speed = path.evaluate(u).d1.norm();
        EXPECT_NEAR(rate, speed, 1e-5 * speed);
      }
    }
  }
}

// The warm-started inversion against the exact one, at the arc lengths of a trapezoidal profile sampled in
// time order (slow near the ends, repeated at standstill), with seeded jumps back and far ahead between.
TEST(ArcLengthCursor, StaysWithinANanometreOfTheExactInversionOnRandomPaths) {
  constexpr double kPositionTolerance = 1e-9;  // m, the accuracy the cursor promises
  std::mt19937_64 rng(kSeed + 4);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> speed(0.05, 3.0);
  for (int trial = 0; trial < kRandomPaths; ++trial) {
    const Path path = random_cubic(rng);
    const ArcLengthTable table(path, trial % 2 == 0 ? 64 : 3);  // coarse cells too: steps across them
    ArcLengthCursor cursor(table);
    const double top = speed(rng);
    const double ramp = std::min(0.5 * table.length(), 0.5 * top * top);  // at 1 m/s²
    const auto distance = [&](double t) {  // s(t) of a trapezoid at 1 m/s², rest until t = 0 and after the end
      const double accel_time = std::sqrt(2.0 * ramp);
      const double peak = accel_time;
      const double cruise = (table.length() - 2.0 * ramp) / peak;
      if (t <= 0.0) return 0.0;
      if (t <= accel_time) return 0.5 * t * t;
      if (t <= accel_time + cruise) return ramp + peak * (t - accel_time);
      const double left = std::max(0.0, 2.0 * accel_time + cruise - t);
      return table.length() - 0.5 * left * left;
    };
    const double end = 2.0 * std::sqrt(2.0 * ramp) + (table.length() - 2.0 * ramp) / std::sqrt(2.0 * ramp);
    for (double t = -0.05; t <= end + 0.05; t += 0.01) {
      double s = distance(t);
      if (unit(rng) < 0.002) s = unit(rng) * table.length();  // a jump, then back to the profile
      const double u = cursor.parameter_at(s);
      const double exact = table.parameter_at(s);
      const double error = (path.evaluate(u).position - path.evaluate(exact).position).norm();
      ASSERT_LE(error, kPositionTolerance) << "trial " << trial << " t " << t << " s " << s;
    }
  }
}

// Nothing accumulates along a long path: 2·10⁵ short steps along 20 km, the last still within a nanometre.
TEST(ArcLengthCursor, KeepsItsAccuracyOverManyStepsOnALongPath) {
  const Path path = make_cubic_path({0.0, 0.0, 0.3}, {20000.0, 500.0, -0.2});
  const ArcLengthTable table(path);
  ArcLengthCursor cursor(table);
  const double step = table.length() / 200000.0;
  for (int i = 0; i <= 200000; ++i) {
    const double s = step * i;
    const double u = cursor.parameter_at(s);
    if (i % 1000 == 0 || i == 200000) {
      ASSERT_LE((path.evaluate(u).position - path.evaluate(table.parameter_at(s)).position).norm(), 1e-9)
          << "step " << i;
    }
  }
}

// The spline's u against the exact inversion at random arc lengths, in order and at random: random cubics,
// hermite and quintic routes through random waypoints (cells of 64 and of 3 per segment), a 20 km cubic, and a
// leg whose speed vanishes (a cusp: its pieces fall back to the exact inversion).
TEST(ArcLengthSpline, StaysWithinANanometreOfTheExactInversionOnRandomPaths) {
  constexpr double kPositionTolerance = 1e-9;  // m, the accuracy the spline promises
  std::mt19937_64 rng(kSeed + 5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> coordinate(-60.0, 60.0);
  std::vector<Path> paths;
  for (int trial = 0; trial < kRandomPaths; ++trial) paths.push_back(random_cubic(rng));
  for (const PathKind kind : {PathKind::hermite, PathKind::quintic}) {
    for (int trial = 0; trial < 5; ++trial) {
      std::vector<Waypoint> via;
      for (int w = 0; w < 3; ++w) via.push_back({coordinate(rng), coordinate(rng), std::nullopt});
      paths.push_back(make_route(kind, {0.0, 0.0, 0.0}, via, {coordinate(rng), coordinate(rng), 1.0}));
    }
  }
  paths.push_back(make_cubic_path({0.0, 0.0, 0.3}, {20000.0, 500.0, -0.2}));
  PolynomialSegment cusp;  // p(u) = (u − 1/2)³ along x: |p'| = 0 at u = 1/2
  cusp.coefficients[0] = {-0.125, 0.0};
  cusp.coefficients[1] = {0.75, 0.0};
  cusp.coefficients[2] = {-1.5, 0.0};
  cusp.coefficients[3] = {1.0, 0.0};
  paths.emplace_back(PathKind::hermite, std::vector<PolynomialSegment>{cusp});
  for (std::size_t i = 0; i < paths.size(); ++i) {
    const Path& path = paths[i];
    const ArcLengthTable table(path, i % 2 == 0 ? 64 : 3);
    const ArcLengthSpline spline(table);
    ASSERT_GE(spline.pieces(), path.segment_count() * (i % 2 == 0 ? 64U : 3U)) << i;
    std::size_t hint = 0;
    for (int k = -2; k <= 4002; ++k) {
      const double s = k % 7 == 0 ? unit(rng) * table.length() : table.length() * k / 4000.0;
      const double u = spline.parameter_at(s, hint);
      const double exact = table.parameter_at(s);
      const double error = (path.evaluate(u).position - path.evaluate(exact).position).norm();
      ASSERT_LE(error, kPositionTolerance) << "path " << i << " s " << s << " of " << table.length();
      ASSERT_EQ(u, spline.parameter_at(s)) << "path " << i << ": the hint only saves the search";
    }
    EXPECT_EQ(spline.parameter_at(-1.0), 0.0);
    EXPECT_EQ(spline.parameter_at(table.length() + 1.0), path.parameter_end());
  }
}

TEST(ArcLength, RefusesAnEmptyGrid) {
  const Path path(PathKind::hermite, {line_segment({0.0, 0.0}, {1.0, 0.0})});
  EXPECT_THROW(ArcLengthTable(path, 0), std::invalid_argument);
}

}  // namespace
}  // namespace formation
