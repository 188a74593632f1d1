// The paper's cubic y(x) path (eq 1–2) and the parametric polynomial segments it is stored as,
// checked against independent computations: the four boundary conditions of eq (2), a separate
// Gaussian elimination in long double, the closed-form derivatives of y(x), the signed curvature of
// docs/design.md, defect 3 and finite differences.

#include "formation/planning/path.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"
#include "support/seeded_trials.hpp"

namespace formation {
namespace {

constexpr int kRandomTrials = 200;
constexpr std::uint64_t kSeed = 20210601;
// Relative tolerances; the values involved are at most ~1e6 (x³ with |x| ≤ 100).
constexpr double kBoundaryTolerance = 1e-9;          // y and y' at the ends, relative to the scale of the terms
constexpr double kEliminationTolerance = 1e-9;       // coefficients, relative to their contribution max|a_k·x^k|
constexpr double kGeometryTolerance = 1e-12;         // positions and headings from the same polynomial
constexpr double kCurvatureTolerance = 1e-10;        // κ relative to max(|κ|, 1e-3)
constexpr double kFiniteDifferenceTolerance = 1e-5;  // central difference, relative

// A pose pair in the cubic's domain: x moves by ±[5, 150] m and both headings are within ±75° of the
// direction of travel (so cos θ has the sign of x2 − x1).
struct PosePair {
  Pose2 start;
  Pose2 goal;
  double sigma;  // +1 toward +x, −1 toward −x
};

PosePair random_pose_pair(std::mt19937_64& rng, double sigma) {
  std::uniform_real_distribution<double> coordinate(-50.0, 50.0);
  std::uniform_real_distribution<double> distance(5.0, 150.0);
  std::uniform_real_distribution<double> deviation(-deg_to_rad(75.0), deg_to_rad(75.0));
  const double base = sigma > 0.0 ? 0.0 : std::numbers::pi;
  PosePair pair;
  pair.sigma = sigma;
  pair.start = {coordinate(rng), coordinate(rng), wrap_angle(base + deviation(rng))};
  pair.goal = {pair.start.x + sigma * distance(rng), coordinate(rng), wrap_angle(base + deviation(rng))};
  return pair;
}

double y_of(const std::array<double, 4>& a, double x) { return a[0] + x * (a[1] + x * (a[2] + x * a[3])); }
double dy_of(const std::array<double, 4>& a, double x) { return a[1] + x * (2.0 * a[2] + x * 3.0 * a[3]); }
double d2y_of(const std::array<double, 4>& a, double x) { return 2.0 * a[2] + 6.0 * a[3] * x; }

// Eq (2) solved on its own, in long double, by Gaussian elimination with partial pivoting.
std::array<double, 4> eliminate(const Pose2& start, const Pose2& goal) {
  using Real = long double;
  const Real x1 = start.x;
  const Real x2 = goal.x;
  Real m[4][5] = {{1, x1, x1 * x1, x1 * x1 * x1, static_cast<Real>(start.y)},
                  {1, x2, x2 * x2, x2 * x2 * x2, static_cast<Real>(goal.y)},
                  {0, 1, 2 * x1, 3 * x1 * x1, std::tan(static_cast<Real>(start.heading))},
                  {0, 1, 2 * x2, 3 * x2 * x2, std::tan(static_cast<Real>(goal.heading))}};
  for (int col = 0; col < 4; ++col) {
    int pivot = col;
    for (int row = col + 1; row < 4; ++row) {
      if (std::fabs(m[row][col]) > std::fabs(m[pivot][col])) pivot = row;
    }
    for (int k = 0; k < 5; ++k) std::swap(m[col][k], m[pivot][k]);
    for (int row = 0; row < 4; ++row) {
      if (row == col) continue;
      const Real factor = m[row][col] / m[col][col];
      for (int k = col; k < 5; ++k) m[row][k] -= factor * m[col][k];
    }
  }
  std::array<double, 4> a{};
  for (int k = 0; k < 4; ++k) a[static_cast<std::size_t>(k)] = static_cast<double>(m[k][4] / m[k][k]);
  return a;
}

double angle_difference(double a, double b) { return std::abs(wrap_angle(a - b)); }

class CubicDirection : public ::testing::TestWithParam<double> {};

TEST_P(CubicDirection, CoefficientsSatisfyEq2BoundaryConditions) {
  std::mt19937_64 rng(kSeed);
  for (int trial = 0; trial < kRandomTrials; ++trial) {
    const PosePair p = random_pose_pair(rng, GetParam());
    const std::array<double, 4> a = solve_cubic_coefficients(p.start, p.goal);
    const auto scale_y = [&](double x) {
      return std::abs(a[0]) + std::abs(a[1] * x) + std::abs(a[2] * x * x) + std::abs(a[3] * x * x * x) + 1.0;
    };
    const auto scale_dy = [&](double x) {
      return std::abs(a[1]) + std::abs(2.0 * a[2] * x) + std::abs(3.0 * a[3] * x * x) + 1.0;
    };
    EXPECT_NEAR(y_of(a, p.start.x), p.start.y, kBoundaryTolerance * scale_y(p.start.x)) << "trial " << trial;
    EXPECT_NEAR(y_of(a, p.goal.x), p.goal.y, kBoundaryTolerance * scale_y(p.goal.x)) << "trial " << trial;
    EXPECT_NEAR(dy_of(a, p.start.x), std::tan(p.start.heading), kBoundaryTolerance * scale_dy(p.start.x))
        << "trial " << trial;
    EXPECT_NEAR(dy_of(a, p.goal.x), std::tan(p.goal.heading), kBoundaryTolerance * scale_dy(p.goal.x))
        << "trial " << trial;
  }
}

TEST_P(CubicDirection, CoefficientsAgreeWithIndependentElimination) {
  std::mt19937_64 rng(kSeed + 1);
  for (int trial = 0; trial < kRandomTrials; ++trial) {
    const PosePair p = random_pose_pair(rng, GetParam());
    const std::array<double, 4> a = solve_cubic_coefficients(p.start, p.goal);
    const std::array<double, 4> b = eliminate(p.start, p.goal);
    const double x_max = std::max(std::abs(p.start.x), std::abs(p.goal.x)) + 1.0;
    // Each coefficient is compared by its contribution to y over the interval, a_k·x^k.
    double contribution = 0.0;
    for (std::size_t k = 0; k < 4; ++k) contribution = std::max(contribution, std::abs(b[k]) * std::pow(x_max, k));
    for (std::size_t k = 0; k < 4; ++k) {
      EXPECT_NEAR(a[k] * std::pow(x_max, k), b[k] * std::pow(x_max, k), kEliminationTolerance * (contribution + 1.0))
          << "trial " << trial << " a" << k;
    }
  }
}

TEST_P(CubicDirection, PathEvaluatesToYOfXWithTheExactHeading) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  test_support::for_seeded_trials(kSeed + 2, kRandomTrials, [&](std::mt19937_64& rng, int trial) {
    const PosePair p = random_pose_pair(rng, GetParam());
    const Path path = make_cubic_path(p.start, p.goal);
    ASSERT_EQ(path.kind(), PathKind::cubic);
    ASSERT_EQ(path.segment_count(), 1U);
    ASSERT_TRUE(path.cubic_coefficients().has_value());
    const std::array<double, 4> a = eliminate(p.start, p.goal);
    const double delta = p.goal.x - p.start.x;
    const double x_max = std::max(std::abs(p.start.x), std::abs(p.goal.x));
    const double scale_x = 1.0 + std::abs(p.start.x) + std::abs(delta);
    // The natural size of the k-th derivative with respect to u: Δ^k·Σ_j |a_j|·j!/(j−k)!·x_max^(j−k).
    const auto size_of = [&](int k) {
      double sum = 1.0;
      for (int j = k; j < 4; ++j) {
        double falling = 1.0;
        for (int i = 0; i < k; ++i) falling *= j - i;
        sum += std::abs(a[static_cast<std::size_t>(j)]) * falling * std::pow(x_max, j - k);
      }
      return sum * std::pow(std::abs(delta), k);
    };
    for (int i = 0; i < 20; ++i) {
      const double u = i == 0 ? 0.0 : (i == 1 ? 1.0 : unit(rng));
      const double x = p.start.x + delta * u;
      const PathPoint point = path.evaluate(u);
      EXPECT_NEAR(point.position.x(), x, kGeometryTolerance * scale_x);
      EXPECT_NEAR(point.position.y(), y_of(a, x), kBoundaryTolerance * size_of(0)) << "u = " << u;
      // The direction of travel is σ·(1, y'(x)); its angle through atan2, never folded by atan.
      const double expected_heading = std::atan2(p.sigma * dy_of(a, x), p.sigma);
      EXPECT_LT(angle_difference(point.heading(), expected_heading), kBoundaryTolerance) << "u = " << u;
      // The derivatives with respect to u are those of y(x) times powers of Δ.
      EXPECT_NEAR(point.d1.x(), delta, kGeometryTolerance * scale_x);
      EXPECT_NEAR(point.d1.y(), dy_of(a, x) * delta, kBoundaryTolerance * size_of(1));
      EXPECT_NEAR(point.d2.y(), d2y_of(a, x) * delta * delta, kBoundaryTolerance * size_of(2));
      EXPECT_NEAR(point.d3.y(), 6.0 * a[3] * delta * delta * delta, kBoundaryTolerance * size_of(3));
      EXPECT_EQ(point.d2.x(), 0.0);
      EXPECT_EQ(point.d3.x(), 0.0);
    }
    // The path starts and ends on the poses, with the poses' headings.
    EXPECT_NEAR(path.evaluate(0.0).position.y(), p.start.y, kBoundaryTolerance * size_of(0));
    EXPECT_NEAR(path.evaluate(1.0).position.x(), p.goal.x, kGeometryTolerance * scale_x);
    EXPECT_NEAR(path.evaluate(1.0).position.y(), p.goal.y, kBoundaryTolerance * size_of(0));
    EXPECT_LT(angle_difference(path.evaluate(0.0).heading(), p.start.heading), 1e-9) << "trial " << trial;
    EXPECT_LT(angle_difference(path.evaluate(1.0).heading(), p.goal.heading), 1e-9) << "trial " << trial;
  });
}

TEST_P(CubicDirection, SignedCurvatureMatchesDesignItem3) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  test_support::for_seeded_trials(kSeed + 3, kRandomTrials, [&](std::mt19937_64& rng, int trial) {
    const PosePair p = random_pose_pair(rng, GetParam());
    const Path path = make_cubic_path(p.start, p.goal);
    const std::array<double, 4> a = eliminate(p.start, p.goal);
    for (int i = 0; i < 10; ++i) {
      const double u = unit(rng);
      const double x = p.start.x + (p.goal.x - p.start.x) * u;
      const double slope = dy_of(a, x);
      const double expected = p.sigma * d2y_of(a, x) / std::pow(1.0 + slope * slope, 1.5);
      EXPECT_NEAR(path.evaluate(u).curvature(), expected, kCurvatureTolerance * std::max(std::abs(expected), 1e-3))
          << "trial " << trial << " u = " << u;
    }
  });
}

TEST_P(CubicDirection, CurvatureRateIsTheArcLengthDerivativeOfCurvature) {
  std::mt19937_64 rng(kSeed + 4);
  std::uniform_real_distribution<double> unit(0.05, 0.95);
  constexpr double kStep = 1e-3;  // in u
  for (int trial = 0; trial < kRandomTrials; ++trial) {
    const PosePair p = random_pose_pair(rng, GetParam());
    const Path path = make_cubic_path(p.start, p.goal);
    const std::array<double, 4> a = eliminate(p.start, p.goal);
    const auto kappa_at = [&](double x) {
      const double slope = dy_of(a, x);
      return p.sigma * d2y_of(a, x) / std::pow(1.0 + slope * slope, 1.5);
    };
    // Arc length between x0 and x1 by Simpson's rule on √(1 + y'²) (the step is tiny, so exact enough).
    const auto arc = [&](double x0, double x1) {
      const double xm = 0.5 * (x0 + x1);
      const auto f = [&](double x) { return std::sqrt(1.0 + dy_of(a, x) * dy_of(a, x)); };
      return std::abs(x1 - x0) / 6.0 * (f(x0) + 4.0 * f(xm) + f(x1));
    };
    for (int i = 0; i < 10; ++i) {
      const double u = unit(rng);
      const double delta = p.goal.x - p.start.x;
      // Central difference dκ/ds over [u − h, u + h], Richardson-extrapolated from h and h/2 (error O(h⁴)).
      const auto difference = [&](double h) {
        const double x_minus = p.start.x + delta * (u - h);
        const double x_plus = p.start.x + delta * (u + h);
        return (kappa_at(x_plus) - kappa_at(x_minus)) / arc(x_minus, x_plus);
      };
      const double numeric = (4.0 * difference(0.5 * kStep) - difference(kStep)) / 3.0;
      const double rate = path.evaluate(u).curvature_rate();
      EXPECT_NEAR(rate, numeric, kFiniteDifferenceTolerance * std::max(std::abs(numeric), 1e-4))
          << "trial " << trial << " u = " << u;
    }
  }
}

TEST_P(CubicDirection, HeadingsStayInTheHalfPlaneOfTravel) {
  // Toward −x every heading along the path is in the 2nd or 3rd quadrant: |θ| > 90°.
  std::mt19937_64 rng(kSeed + 5);
  for (int trial = 0; trial < 50; ++trial) {
    const PosePair p = random_pose_pair(rng, GetParam());
    const Path path = make_cubic_path(p.start, p.goal);
    for (int i = 0; i <= 100; ++i) {
      const double heading = path.evaluate(i / 100.0).heading();
      if (p.sigma > 0.0) {
        EXPECT_LT(std::abs(heading), std::numbers::pi / 2.0);
      } else {
        EXPECT_GT(std::abs(heading), std::numbers::pi / 2.0);
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(TowardPlusAndMinusX, CubicDirection, ::testing::Values(1.0, -1.0),
                         [](const ::testing::TestParamInfo<double>& info) {
                           return info.param > 0.0 ? std::string("plus_x") : std::string("minus_x");
                         });

TEST(CubicPath, SecondAndThirdQuadrantHeadingsAreNotFolded) {
  // start (0, 0, 150°), goal (−100, −30, 200°): atan(Δy/Δx) would give −30° and 20°.
  const Pose2 start{0.0, 0.0, deg_to_rad(150.0)};
  const Pose2 goal{-100.0, -30.0, deg_to_rad(200.0)};
  const Path path = make_cubic_path(start, goal);
  EXPECT_NEAR(path.evaluate(0.0).heading(), deg_to_rad(150.0), 1e-12);
  EXPECT_NEAR(path.evaluate(1.0).heading(), deg_to_rad(-160.0), 1e-12);  // 200° wrapped to (−180°, 180°]
  EXPECT_NEAR(path.evaluate(1.0).position.x(), -100.0, 1e-12);
  EXPECT_NEAR(path.evaluate(1.0).position.y(), -30.0, 1e-9);
}

TEST(CubicPath, StraightLineHasZeroCurvature) {
  const Pose2 start{-10.0, 5.0, deg_to_rad(45.0)};
  const Pose2 goal{10.0, 25.0, deg_to_rad(45.0)};
  const Path path = make_cubic_path(start, goal);
  for (int i = 0; i <= 10; ++i) {
    const PathPoint point = path.evaluate(i / 10.0);
    EXPECT_NEAR(point.curvature(), 0.0, 1e-12);
    EXPECT_NEAR(point.curvature_rate(), 0.0, 1e-12);
    EXPECT_NEAR(point.heading(), deg_to_rad(45.0), 1e-12);
  }
}

std::string refusal(const Pose2& start, const Pose2& goal) {
  try {
    static_cast<void>(solve_cubic_coefficients(start, goal));
  } catch (const ParameterError& error) {
    return error.field() + " | " + error.what();
  }
  return "accepted";
}

TEST(CubicPath, RefusesHeadingsOutsideTheDomain) {
  // The paper's Fig. 6: θ1 = 130° with the goal toward +x.
  const std::string fig6 = refusal({0.0, 0.0, deg_to_rad(130.0)}, {100.0, 40.0, deg_to_rad(80.0)});
  EXPECT_NE(fig6.find("leader.start.heading_deg |"), std::string::npos) << fig6;
  EXPECT_NE(fig6.find("130"), std::string::npos) << fig6;
  EXPECT_NE(fig6.find("domain"), std::string::npos) << fig6;
  EXPECT_NE(fig6.find("+x"), std::string::npos) << fig6;
  EXPECT_NE(fig6.find("hermite"), std::string::npos) << fig6;

  // The goal heading is checked too, and ±90° (tan undefined) is refused.
  const std::string goal_bad = refusal({0.0, 0.0, deg_to_rad(30.0)}, {100.0, 40.0, deg_to_rad(100.0)});
  EXPECT_NE(goal_bad.find("leader.goal.heading_deg |"), std::string::npos) << goal_bad;
  EXPECT_NE(refusal({0.0, 0.0, deg_to_rad(90.0)}, {100.0, 40.0, 0.0}).find("leader.start.heading_deg"),
            std::string::npos);
  EXPECT_NE(refusal({0.0, 0.0, 0.0}, {100.0, 40.0, deg_to_rad(-90.0)}).find("leader.goal.heading_deg"),
            std::string::npos);
  // Toward −x a heading toward +x is refused, and the message says which way the goal lies.
  const std::string minus = refusal({0.0, 0.0, deg_to_rad(170.0)}, {-100.0, 0.0, deg_to_rad(10.0)});
  EXPECT_NE(minus.find("leader.goal.heading_deg |"), std::string::npos) << minus;
  EXPECT_NE(minus.find("-x"), std::string::npos) << minus;
  // x2 == x1: y(x) cannot move.
  const std::string vertical = refusal({5.0, 0.0, 0.0}, {5.0, 40.0, 0.0});
  EXPECT_NE(vertical.find("leader.goal.x |"), std::string::npos) << vertical;
}

TEST(PolynomialSegment, DerivativesMatchCentralDifferences) {
  std::mt19937_64 rng(kSeed + 6);
  std::uniform_real_distribution<double> coefficient(-3.0, 3.0);
  std::uniform_real_distribution<double> unit(0.1, 0.9);
  constexpr double kStep = 1e-5;
  for (int trial = 0; trial < 50; ++trial) {
    PolynomialSegment segment;
    for (auto& c : segment.coefficients) c = {coefficient(rng), coefficient(rng)};
    const double u = unit(rng);
    // Order 0 is the polynomial itself, summed directly.
    Eigen::Vector2d direct = Eigen::Vector2d::Zero();
    for (std::size_t k = 0; k < 6; ++k) direct += segment.coefficients[k] * std::pow(u, static_cast<double>(k));
    EXPECT_LT((segment.derivative(u, 0) - direct).norm(), 1e-12);
    for (int order = 0; order < 3; ++order) {
      const Eigen::Vector2d numeric =
          (segment.derivative(u + kStep, order) - segment.derivative(u - kStep, order)) / (2.0 * kStep);
      EXPECT_LT((segment.derivative(u, order + 1) - numeric).norm(), 1e-6 * (1.0 + numeric.norm()))
          << "order " << order + 1;
    }
  }
}

TEST(Path, EvaluatesEachSegmentOnItsOwnParameterAndClamps) {
  PolynomialSegment first;  // (u, 0)
  first.coefficients[1] = {1.0, 0.0};
  PolynomialSegment second;  // (1 + u, u²): starts where the first ends
  second.coefficients[0] = {1.0, 0.0};
  second.coefficients[1] = {1.0, 0.0};
  second.coefficients[2] = {0.0, 1.0};
  const Path path(PathKind::hermite, {first, second});
  EXPECT_EQ(path.parameter_end(), 2.0);
  EXPECT_FALSE(path.cubic_coefficients().has_value());
  EXPECT_NEAR(path.evaluate(0.5).position.x(), 0.5, 1e-15);
  EXPECT_NEAR(path.evaluate(1.5).position.x(), 1.5, 1e-15);
  EXPECT_NEAR(path.evaluate(1.5).position.y(), 0.25, 1e-15);
  EXPECT_NEAR(path.evaluate(2.0).position.y(), 1.0, 1e-15);   // the end of the last segment
  EXPECT_NEAR(path.evaluate(7.0).position.y(), 1.0, 1e-15);   // clamped
  EXPECT_NEAR(path.evaluate(-1.0).position.x(), 0.0, 1e-15);  // clamped
  // Left turn on the parabola: positive curvature 2/(1 + 4u²)^(3/2).
  EXPECT_NEAR(path.evaluate(1.5).curvature(), 2.0 / std::pow(1.0 + 4.0 * 0.25, 1.5), 1e-12);
  EXPECT_THROW(Path(PathKind::hermite, {}), std::invalid_argument);
}

TEST(Path, KindNames) {
  EXPECT_EQ(to_string(PathKind::cubic), "cubic");
  EXPECT_EQ(to_string(PathKind::hermite), "hermite");
  EXPECT_EQ(to_string(PathKind::quintic), "quintic");
}

}  // namespace
}  // namespace formation
