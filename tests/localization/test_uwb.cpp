#include "formation/localization/uwb.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <array>
#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "formation/core/validation.hpp"
#include "support/expect_parameter_error.hpp"

namespace formation {
namespace {

using test_support::expect_parameter_message;

constexpr double kNoiselessTolerance = 1e-9;   // [m] position error for exact ranges, coordinates ~100 m
constexpr double kCrbTolerance = 0.10;         // Monte-Carlo RMSE within 10 % of √trace(CRB)
constexpr double kCovarianceTolerance = 0.15;  // whitened sample covariance eigenvalues within 1 ± this
constexpr int kMonteCarloTrials = 2000;
constexpr double kSigma = 0.1;  // [m]

// A hall of four anchors 2.5 m high around (0, 0)-(100, 40), the geometry the ranger's distance and
// validation cases below are worked out for (set here, not taken from UwbParams' defaults).
std::vector<Eigen::Vector3d> hall_anchors() {
  return {{-10.0, -20.0, 2.5}, {110.0, -20.0, 2.5}, {110.0, 60.0, 2.5}, {-10.0, 60.0, 2.5}};
}

std::vector<RangeMeasurement> exact_ranges(const std::vector<Eigen::Vector3d>& anchors, const Eigen::Vector2d& xy,
                                           double tag_height) {
  std::vector<RangeMeasurement> out;
  for (std::size_t i = 0; i < anchors.size(); ++i) {
    out.push_back({i, (Eigen::Vector3d(xy.x(), xy.y(), tag_height) - anchors[i]).norm()});
  }
  return out;
}

// Random anchors in a 100 m × 80 m hall at heights 0.5–4 m that pass UwbParams::validate.
std::vector<Eigen::Vector3d> random_anchors(std::mt19937_64& rng, int count) {
  std::uniform_real_distribution<double> x(-50.0, 50.0);
  std::uniform_real_distribution<double> y(-40.0, 40.0);
  std::uniform_real_distribution<double> z(0.5, 4.0);
  while (true) {
    UwbParams params;
    params.anchors.clear();
    for (int i = 0; i < count; ++i) params.anchors.emplace_back(x(rng), y(rng), z(rng));
    try {
      params.validate();
      return params.anchors;
    } catch (const ParameterError&) {
      // Nearly collinear draw: draw again.
    }
  }
}

// A point inside the anchors' bounding box, enlarged by 10 % ("inside or near the hull").
Eigen::Vector2d random_point_near(const std::vector<Eigen::Vector3d>& anchors, std::mt19937_64& rng) {
  Eigen::Vector2d lo = anchors[0].head<2>();
  Eigen::Vector2d hi = lo;
  for (const Eigen::Vector3d& a : anchors) {
    lo = lo.cwiseMin(a.head<2>());
    hi = hi.cwiseMax(a.head<2>());
  }
  const Eigen::Vector2d margin = 0.1 * (hi - lo);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  return (lo - margin).array() + Eigen::Array2d(u(rng), u(rng)) * (hi - lo + 2.0 * margin).array();
}

bool all_finite(const UwbFix& fix) { return fix.position.allFinite() && fix.covariance.allFinite(); }

TEST(UwbEstimate, NoiselessRangesRecoverThePositionAndTheLinearGuessIsExact) {
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int> count(3, 8);
  std::uniform_real_distribution<double> height(0.0, 2.0);
  for (int trial = 0; trial < 500; ++trial) {
    const std::vector<Eigen::Vector3d> anchors = random_anchors(rng, count(rng));
    // Far from the origin too, so that the centring inside the estimator is exercised.
    const Eigen::Vector3d shift = trial % 2 == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(1000.0, -500.0, 0.0);
    std::vector<Eigen::Vector3d> shifted = anchors;
    for (Eigen::Vector3d& a : shifted) a += shift;
    const Eigen::Vector2d xy = random_point_near(anchors, rng) + shift.head<2>();
    const double h = height(rng);
    const std::vector<RangeMeasurement> ranges = exact_ranges(shifted, xy, h);

    const std::optional<Eigen::Vector2d> guess = linear_position_guess(shifted, ranges, h);
    ASSERT_TRUE(guess.has_value()) << "trial " << trial;
    EXPECT_LT((*guess - xy).norm(), kNoiselessTolerance) << "trial " << trial;

    const UwbFix fix = estimate_position(shifted, ranges, h, kSigma);
    ASSERT_EQ(fix.status, UwbStatus::ok) << "trial " << trial;
    EXPECT_LT((fix.position - xy).norm(), kNoiselessTolerance) << "trial " << trial;
    EXPECT_EQ(fix.ranges_used, anchors.size());
    EXPECT_EQ(fix.rejected, 0U);
    EXPECT_GE(fix.iterations, 1);
    // With exact ranges the reported covariance is σ²(JᵀJ)⁻¹ at the truth, i.e. the CRB.
    const Eigen::Matrix2d crb = position_crb(shifted, xy, h, kSigma);
    EXPECT_LT((fix.covariance - crb).norm(), 1e-9 * crb.norm()) << "trial " << trial;
  }
}

// A reference maximum-likelihood fix for the comparison below, written independently of the estimator's
// one-pass sums: dense residuals and Jacobian, LDLT steps, the cost compared at every halving down to
// 2⁻³⁰ (the estimator stops halving below its step tolerance), from the same linear guess.
Eigen::Vector2d reference_fix(const std::vector<Eigen::Vector3d>& anchors, const std::vector<RangeMeasurement>& ranges,
                              double h, const Eigen::Vector2d& start) {
  const auto n = static_cast<Eigen::Index>(ranges.size());
  const auto residuals = [&](const Eigen::Vector2d& p, Eigen::MatrixX2d* jacobian) {
    Eigen::VectorXd e(n);
    if (jacobian != nullptr) jacobian->resize(n, 2);
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector3d diff =
          Eigen::Vector3d(p.x(), p.y(), h) - anchors[ranges[static_cast<std::size_t>(i)].anchor];
      e(i) = ranges[static_cast<std::size_t>(i)].range_m - diff.norm();
      if (jacobian != nullptr) jacobian->row(i) = diff.head<2>().transpose() / diff.norm();
    }
    return e;
  };
  Eigen::Vector2d p = start;
  for (int it = 0; it < 50; ++it) {
    Eigen::MatrixX2d j;
    const Eigen::VectorXd e = residuals(p, &j);
    const Eigen::Vector2d step = (j.transpose() * j).ldlt().solve(j.transpose() * e);
    double scale = 1.0;
    bool improved = false;
    for (int halving = 0; halving <= 30 && !improved; ++halving, scale *= 0.5) {
      improved = residuals(p + scale * step, nullptr).squaredNorm() <= e.squaredNorm();
      if (improved) p += scale * step;
    }
    if (!improved || (scale * step).norm() < 1e-12) break;
  }
  return p;
}

// The estimator against the reference on noisy ranges without outliers, anchors 3–8 in a 100 m hall, far
// from the origin too: the same minimum to 1e-5 of its standard deviation (σ²(JᵀJ)⁻¹; comparing
// costs of ~nσ² resolves the flat minimum to ~1e-8 m, more along a weak direction), and the covariance
// from JᵀJ there.
TEST(UwbEstimate, AgreesWithADenseGaussNewtonReference) {
  constexpr double kReferenceTolerance = 1e-5;  // whitened distance between the two fixes (8e-7 seen in 30 000)
  double worst = 0.0;
  std::mt19937_64 rng(23);
  std::uniform_int_distribution<int> count(3, 8);
  std::normal_distribution<double> noise(0.0, kSigma);
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<Eigen::Vector3d> anchors = random_anchors(rng, count(rng));
    const Eigen::Vector3d shift = trial % 2 == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(3000.0, -2000.0, 0.0);
    for (Eigen::Vector3d& a : anchors) a += shift;
    const Eigen::Vector2d xy = random_point_near(anchors, rng);
    const double h = 0.3;
    std::vector<RangeMeasurement> ranges = exact_ranges(anchors, xy, h);
    for (RangeMeasurement& m : ranges) m.range_m += noise(rng);
    UwbEstimatorOptions options;
    options.reject_outliers = false;
    const UwbFix fix = estimate_position(anchors, ranges, h, kSigma, options);
    // Where the geometry is poor Gauss–Newton converges slowly and may stop at max_iterations.
    ASSERT_TRUE(fix.status == UwbStatus::ok || fix.status == UwbStatus::not_converged) << "trial " << trial;
    if (fix.status != UwbStatus::ok) continue;
    const std::optional<Eigen::Vector2d> guess = linear_position_guess(anchors, ranges, h);
    ASSERT_TRUE(guess.has_value());
    const Eigen::Vector2d reference = reference_fix(anchors, ranges, h, *guess);
    Eigen::Matrix2d information = Eigen::Matrix2d::Zero();
    for (const RangeMeasurement& m : ranges) {
      const Eigen::Vector3d diff = Eigen::Vector3d(reference.x(), reference.y(), h) - anchors[m.anchor];
      const Eigen::Vector2d u = diff.head<2>() / diff.norm();
      information += u * u.transpose();
    }
    const Eigen::Matrix2d covariance = kSigma * kSigma * information.inverse();
    const Eigen::Vector2d difference = fix.position - reference;
    const double whitened = std::sqrt(difference.dot(covariance.ldlt().solve(difference)));
    EXPECT_LT(whitened, kReferenceTolerance) << "trial " << trial << ": " << difference.norm() << " m";
    worst = std::max(worst, whitened);
    // σ²(JᵀJ)⁻¹, or that widened by a χ² factor above 1 when the residuals fail the test.
    const double widening = fix.covariance.trace() / covariance.trace();
    EXPECT_GT(widening, 1.0 - 1e-6) << "trial " << trial;
    EXPECT_LT((fix.covariance - widening * covariance).norm(), 1e-6 * fix.covariance.norm()) << "trial " << trial;
  }
  std::cout << "worst whitened distance from the reference: " << worst << "\n";
}

TEST(UwbEstimate, CramerRaoBoundByIndependentFisherInformation) {
  // Fisher information from numerical derivatives of the range model, not from the unit vectors.
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    const std::vector<Eigen::Vector3d> anchors = random_anchors(rng, 5);
    const Eigen::Vector2d xy = random_point_near(anchors, rng);
    const double h = 0.3;
    Eigen::Matrix2d information = Eigen::Matrix2d::Zero();
    for (const Eigen::Vector3d& a : anchors) {
      const auto range = [&](const Eigen::Vector2d& p) { return (Eigen::Vector3d(p.x(), p.y(), h) - a).norm(); };
      constexpr double step = 1e-5;
      const Eigen::Vector2d dx(step, 0.0);
      const Eigen::Vector2d dy(0.0, step);
      const Eigen::Vector2d grad((range(xy + dx) - range(xy - dx)) / (2 * step),
                                 (range(xy + dy) - range(xy - dy)) / (2 * step));
      information += grad * grad.transpose() / (kSigma * kSigma);
    }
    const Eigen::Matrix2d expected = information.inverse();
    EXPECT_LT((position_crb(anchors, xy, h, kSigma) - expected).norm(), 1e-6 * expected.norm());
  }
  // One anchor cannot fix two coordinates: the bound is infinite, not NaN.
  const std::vector<Eigen::Vector3d> one{{0.0, 0.0, 2.0}};
  const Eigen::Matrix2d singular = position_crb(one, Eigen::Vector2d(3.0, 4.0), 0.3, kSigma);
  EXPECT_TRUE(std::isinf(singular(0, 0)) && std::isinf(singular(1, 1)));
}

TEST(UwbEstimate, MonteCarloRmseMeetsTheCramerRaoBound) {
  std::mt19937_64 rng(2024);
  const std::array<int, 5> anchor_counts{4, 5, 6, 7, 8};
  for (std::size_t g = 0; g < anchor_counts.size(); ++g) {
    const std::vector<Eigen::Vector3d> anchors = random_anchors(rng, anchor_counts[g]);
    const Eigen::Vector2d xy = random_point_near(anchors, rng);
    const double h = 0.3;
    const std::vector<RangeMeasurement> truth = exact_ranges(anchors, xy, h);
    std::normal_distribution<double> noise(0.0, kSigma);

    double squared_error = 0.0;
    Eigen::Vector2d mean_error = Eigen::Vector2d::Zero();
    Eigen::Matrix2d second_moment = Eigen::Matrix2d::Zero();
    Eigen::Matrix2d mean_reported = Eigen::Matrix2d::Zero();
    for (int t = 0; t < kMonteCarloTrials; ++t) {
      std::vector<RangeMeasurement> ranges = truth;
      for (RangeMeasurement& r : ranges) r.range_m += noise(rng);
      const UwbFix fix = estimate_position(anchors, ranges, h, kSigma);
      ASSERT_EQ(fix.status, UwbStatus::ok);
      const Eigen::Vector2d e = fix.position - xy;
      squared_error += e.squaredNorm();
      mean_error += e;
      second_moment += e * e.transpose();
      mean_reported += fix.covariance;
    }
    const double n = kMonteCarloTrials;
    mean_error /= n;
    mean_reported /= n;
    const Eigen::Matrix2d sample_cov = (second_moment - n * mean_error * mean_error.transpose()) / (n - 1.0);
    const double rmse = std::sqrt(squared_error / n);
    const Eigen::Matrix2d crb = position_crb(anchors, xy, h, kSigma);
    const double ratio = rmse / std::sqrt(crb.trace());

    // Whitening by the reported covariance turns a matching sample covariance into the identity.
    const Eigen::LLT<Eigen::Matrix2d> llt(mean_reported);
    const Eigen::Matrix2d l_inv = llt.matrixL().solve(Eigen::Matrix2d::Identity());
    const Eigen::Matrix2d whitened = l_inv * sample_cov * l_inv.transpose();
    const Eigen::Vector2d eig = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(whitened).eigenvalues();

    std::cout << "geometry " << g << ": " << anchor_counts[g]
              << " anchors, sqrt(trace CRB) = " << std::sqrt(crb.trace()) << " m, RMSE/CRB = " << ratio
              << ", whitened covariance eigenvalues " << eig.transpose() << "\n";
    EXPECT_NEAR(ratio, 1.0, kCrbTolerance) << "geometry " << g;
    EXPECT_NEAR(eig(0), 1.0, kCovarianceTolerance) << "geometry " << g;
    EXPECT_NEAR(eig(1), 1.0, kCovarianceTolerance) << "geometry " << g;
  }
}

TEST(UwbEstimate, StatusesForTooFewRangesAndDegenerateGeometry) {
  const std::vector<Eigen::Vector3d> anchors{{0.0, 0.0, 2.5}, {40.0, 0.0, 2.5}, {20.0, 30.0, 2.5}};
  const Eigen::Vector2d xy(15.0, 10.0);
  std::vector<RangeMeasurement> ranges = exact_ranges(anchors, xy, 0.3);
  ranges.pop_back();
  const UwbFix two = estimate_position(anchors, ranges, 0.3, kSigma);
  EXPECT_EQ(two.status, UwbStatus::too_few_ranges);
  EXPECT_EQ(two.ranges_used, 2U);
  EXPECT_TRUE(all_finite(two));
  EXPECT_EQ(two.covariance, kUnknownPositionVariance * Eigen::Matrix2d::Identity());
  EXPECT_FALSE(linear_position_guess(anchors, ranges, 0.3).has_value());

  // Collinear anchors fix the tag only up to its mirror image across their line.
  const std::vector<Eigen::Vector3d> line{{0.0, 0.0, 2.5}, {20.0, 10.0, 2.0}, {40.0, 20.0, 3.0}};
  const UwbFix collinear = estimate_position(line, exact_ranges(line, xy, 0.3), 0.3, kSigma);
  EXPECT_EQ(collinear.status, UwbStatus::degenerate_geometry);
  EXPECT_EQ(collinear.ranges_used, 3U);
  EXPECT_TRUE(all_finite(collinear));
  EXPECT_FALSE(linear_position_guess(line, exact_ranges(line, xy, 0.3), 0.3).has_value());

  // Three ranges to the same anchor are three ranges but one circle.
  const std::vector<RangeMeasurement> same{{0, 10.0}, {0, 10.1}, {0, 9.9}};
  EXPECT_EQ(estimate_position(anchors, same, 0.3, kSigma).status, UwbStatus::degenerate_geometry);

  // An iteration budget too small to converge is reported, with a usable (finite) iterate.
  UwbEstimatorOptions one_step;
  one_step.max_iterations = 1;
  std::vector<RangeMeasurement> noisy = exact_ranges(anchors, xy, 0.3);
  noisy[0].range_m += 0.3;
  const UwbFix cut = estimate_position(anchors, noisy, 0.3, kSigma, one_step);
  EXPECT_EQ(cut.status, UwbStatus::not_converged);
  EXPECT_EQ(cut.iterations, 1);
  EXPECT_TRUE(all_finite(cut));
}

TEST(UwbEstimate, InvalidInputNeverThrowsAndStaysFinite) {
  const std::vector<Eigen::Vector3d> anchors = UwbParams{}.anchors;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<RangeMeasurement> good = exact_ranges(anchors, Eigen::Vector2d(30.0, 20.0), 0.3);

  const auto check = [&](std::span<const Eigen::Vector3d> a, std::span<const RangeMeasurement> r, double h,
                         double sigma, UwbStatus expected, std::size_t used) {
    UwbFix fix;
    EXPECT_NO_THROW(fix = estimate_position(a, r, h, sigma));
    EXPECT_EQ(fix.status, expected);
    EXPECT_EQ(fix.ranges_used, used);
    EXPECT_TRUE(all_finite(fix));
  };
  check({}, {}, 0.3, kSigma, UwbStatus::too_few_ranges, 0);
  check(anchors, {}, 0.3, kSigma, UwbStatus::too_few_ranges, 0);
  check(anchors, good, nan, kSigma, UwbStatus::too_few_ranges, 0);
  check(anchors, good, 0.3, nan, UwbStatus::too_few_ranges, 0);
  check(anchors, good, 0.3, 0.0, UwbStatus::too_few_ranges, 0);
  check(anchors, good, 0.3, -1.0, UwbStatus::too_few_ranges, 0);

  std::vector<RangeMeasurement> bad = good;
  bad[0].range_m = nan;
  bad[1].range_m = -inf;
  check(anchors, bad, 0.3, kSigma, UwbStatus::too_few_ranges, 2);
  bad = good;
  bad[3].anchor = 17;  // no such anchor
  check(anchors, bad, 0.3, kSigma, UwbStatus::ok, 3);
  std::vector<Eigen::Vector3d> nan_anchors = anchors;
  nan_anchors[2].x() = nan;
  check(nan_anchors, good, 0.3, kSigma, UwbStatus::ok, 3);
  nan_anchors[1].z() = inf;
  check(nan_anchors, good, 0.3, kSigma, UwbStatus::too_few_ranges, 2);
}

// Ranges from `anchors` to `xy` with seeded noise, plus `bias` on range `outlier`.
std::vector<RangeMeasurement> ranges_with_outlier(const std::vector<Eigen::Vector3d>& anchors,
                                                  const Eigen::Vector2d& xy, std::size_t outlier, double bias,
                                                  std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, kSigma);
  std::vector<RangeMeasurement> ranges = exact_ranges(anchors, xy, 0.3);
  for (RangeMeasurement& r : ranges) r.range_m += noise(rng);
  ranges[outlier].range_m += bias;
  return ranges;
}

bool within(const UwbFix& fix, const Eigen::Vector2d& xy, double bound) {
  const Eigen::Vector2d e = fix.position - xy;
  return e.dot(fix.covariance.inverse() * e) < bound;
}

TEST(UwbEstimate, GrossOutlierAmongSixRangesIsRejected) {
  // "Within a few σ" in the metric of the reported covariance: the χ²(2) 99.99 % quantile.
  const double bound = chi_square_quantile(0.9999, 2);
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> bias(2.0, 10.0);  // 20σ to 100σ, NLOS-like
  std::uniform_real_distribution<double> x(0.0, 100.0);
  std::uniform_real_distribution<double> y(-10.0, 50.0);

  // Six anchors around a hall: every outlier, anywhere inside, is found.
  const std::vector<Eigen::Vector3d> hall{{-10.0, -20.0, 2.5}, {45.0, -25.0, 3.0}, {110.0, -20.0, 2.5},
                                          {110.0, 60.0, 2.5},  {50.0, 65.0, 3.0},  {-10.0, 60.0, 2.5}};
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Vector2d xy(x(rng), y(rng));
    const auto outlier = static_cast<std::size_t>(trial) % hall.size();
    const double b = bias(rng);
    const std::vector<RangeMeasurement> ranges = ranges_with_outlier(hall, xy, outlier, b, rng);
    const UwbFix fix = estimate_position(hall, ranges, 0.3, kSigma);
    ASSERT_EQ(fix.status, UwbStatus::ok) << "trial " << trial;
    EXPECT_EQ(fix.rejected, 1U) << "trial " << trial;
    EXPECT_EQ(fix.ranges_used, 5U) << "trial " << trial;
    EXPECT_TRUE(within(fix, xy, bound)) << "trial " << trial << ", error " << (fix.position - xy).norm() << " m";

    // Without rejection the inconsistent residual widens the reported covariance.
    UwbEstimatorOptions keep;
    keep.reject_outliers = false;
    const UwbFix kept = estimate_position(hall, ranges, 0.3, kSigma, keep);
    EXPECT_EQ(kept.rejected, 0U);
    EXPECT_GT(kept.covariance.trace(), 4.0 * position_crb(hall, xy, 0.3, kSigma).trace()) << "trial " << trial;
  }

  // Random six-anchor geometries include ones where the outlier's anchor alone constrains a direction
  // and drags the first fit metres away; nearly all must still be found.
  int found = 0;
  constexpr int kTrials = 300;
  for (int trial = 0; trial < kTrials; ++trial) {
    const std::vector<Eigen::Vector3d> anchors = random_anchors(rng, 6);
    const Eigen::Vector2d xy = random_point_near(anchors, rng);
    const auto outlier = static_cast<std::size_t>(trial) % anchors.size();
    const double b = bias(rng);
    const UwbFix fix = estimate_position(anchors, ranges_with_outlier(anchors, xy, outlier, b, rng), 0.3, kSigma);
    ASSERT_EQ(fix.status, UwbStatus::ok) << "trial " << trial;
    if (fix.rejected == 1 && fix.ranges_used == 5 && within(fix, xy, bound)) ++found;
  }
  std::cout << "outlier among 6 ranges, random geometries: found " << found << " of " << kTrials << "\n";
  EXPECT_GE(found, kTrials * 98 / 100);
}

TEST(UwbEstimate, OutlierAmongFourRangesIsRejectedOrCoveredByTheCovariance) {
  // Four ranges leave one residual dof per subset: when two subsets fit, the outlier cannot be told
  // apart, all ranges stay, and the widened covariance must cover the error instead.
  const double bound = chi_square_quantile(0.9999, 2);
  const std::vector<Eigen::Vector3d> anchors = UwbParams{}.anchors;
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> bias(2.0, 10.0);
  std::uniform_real_distribution<double> x(0.0, 100.0);
  std::uniform_real_distribution<double> y(-10.0, 50.0);
  constexpr int kTrials = 500;
  int covered = 0;
  int rejected = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    const Eigen::Vector2d xy(x(rng), y(rng));
    const double b = bias(rng);
    const UwbFix fix = estimate_position(
        anchors, ranges_with_outlier(anchors, xy, static_cast<std::size_t>(trial) % 4, b, rng), 0.3, kSigma);
    ASSERT_EQ(fix.status, UwbStatus::ok);
    if (within(fix, xy, bound)) ++covered;
    if (fix.rejected == 1) ++rejected;
  }
  std::cout << "outlier among 4 ranges (default hall): rejected " << rejected << ", covered " << covered << " of "
            << kTrials << "\n";
  EXPECT_GE(covered, kTrials * 99 / 100);
  EXPECT_GE(rejected, kTrials * 80 / 100);
}

TEST(UwbEstimate, ChiSquareQuantileMatchesTables) {
  EXPECT_NEAR(chi_square_quantile(0.999, 2), -2.0 * std::log(0.001), 1e-10);
  EXPECT_NEAR(chi_square_quantile(0.5, 2), -2.0 * std::log(0.5), 1e-10);
  // Values from published χ² tables (NIST/SEMATECH e-Handbook, 1.3.6.7.4).
  EXPECT_NEAR(chi_square_quantile(0.95, 1), 3.841, 1e-3);
  EXPECT_NEAR(chi_square_quantile(0.999, 1), 10.828, 1e-3);
  EXPECT_NEAR(chi_square_quantile(0.95, 3), 7.815, 1e-3);
  EXPECT_NEAR(chi_square_quantile(0.95, 4), 9.488, 1e-3);
  EXPECT_NEAR(chi_square_quantile(0.99, 6), 16.812, 1e-3);
  EXPECT_NEAR(chi_square_quantile(0.999, 5), 20.515, 1e-3);
  EXPECT_NEAR(chi_square_quantile(0.05, 10), 3.940, 1e-3);
  EXPECT_TRUE(std::isnan(chi_square_quantile(1.0, 2)));
  EXPECT_TRUE(std::isnan(chi_square_quantile(0.0, 2)));
  EXPECT_TRUE(std::isnan(chi_square_quantile(0.5, 0)));
}

TEST(UwbRanger, DeterministicForASeed) {
  UwbRanger a(UwbParams{}, 42);
  UwbRanger b(UwbParams{}, 42);
  UwbRanger c(UwbParams{}, 43);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d xy(i * 1.0, i * 0.4);
    const std::vector<RangeMeasurement> ra = a.measure(xy);
    const std::vector<RangeMeasurement> rb = b.measure(xy);
    const std::vector<RangeMeasurement> rc = c.measure(xy);
    ASSERT_EQ(ra.size(), rb.size());
    for (std::size_t k = 0; k < ra.size(); ++k) {
      EXPECT_EQ(ra[k].anchor, rb[k].anchor);
      EXPECT_EQ(ra[k].range_m, rb[k].range_m);
    }
    differs = differs || ra[0].range_m != rc[0].range_m;
  }
  EXPECT_TRUE(differs);
}

// The errors of `calls` rounds of `ranger` at `xy`, against the exact ranges.
std::vector<double> range_errors(UwbRanger& ranger, const UwbParams& params, const Eigen::Vector2d& xy, int calls) {
  const std::vector<RangeMeasurement> truth = exact_ranges(params.anchors, xy, params.tag_height);
  std::vector<double> errors;
  for (int i = 0; i < calls; ++i) {
    for (const RangeMeasurement& r : ranger.measure(xy)) errors.push_back(r.range_m - truth[r.anchor].range_m);
  }
  return errors;
}

TEST(UwbRanger, NoiseHasTheConfiguredMeanAndStandardDeviation) {
  UwbParams params;
  UwbRanger ranger(params, 7);
  constexpr int kCalls = 5000;
  const std::vector<double> errors = range_errors(ranger, params, Eigen::Vector2d(30.0, 10.0), kCalls);
  ASSERT_EQ(errors.size(), kCalls * 4U);
  double sum = 0.0;
  double sum2 = 0.0;
  for (const double e : errors) {
    sum += e;
    sum2 += e * e;
  }
  const double n = static_cast<double>(errors.size());
  const double mean = sum / n;
  const double std_dev = std::sqrt((sum2 - n * mean * mean) / (n - 1));
  // 5σ bounds of the sample mean (σ/√n) and of the sample standard deviation (σ/√(2n)).
  EXPECT_NEAR(mean, 0.0, 5.0 * params.range_noise_std / std::sqrt(n));
  EXPECT_NEAR(std_dev, params.range_noise_std, 5.0 * params.range_noise_std / std::sqrt(2.0 * n));
}

TEST(UwbRanger, LossProbabilityHoldsWithinABinomialBound) {
  UwbParams params;
  params.loss_probability = 0.3;
  UwbRanger ranger(params, 9);
  constexpr int kCalls = 5000;
  std::size_t delivered = 0;
  for (int i = 0; i < kCalls; ++i) delivered += ranger.measure(Eigen::Vector2d(50.0, 20.0)).size();
  const double trials = kCalls * 4.0;
  const double expected = trials * (1.0 - params.loss_probability);
  const double sd = std::sqrt(trials * params.loss_probability * (1.0 - params.loss_probability));
  EXPECT_NEAR(static_cast<double>(delivered), expected, 5.0 * sd);
}

TEST(UwbRanger, OutliersArePositiveBoundedAndAsFrequentAsConfigured) {
  UwbParams params;
  params.range_noise_std = 1e-6;
  params.outlier_probability = 0.2;
  params.outlier_magnitude = 2.0;
  UwbRanger ranger(params, 13);
  const Eigen::Vector2d xy(20.0, 30.0);
  const std::vector<RangeMeasurement> truth = exact_ranges(params.anchors, xy, params.tag_height);
  constexpr int kCalls = 5000;
  int outliers = 0;
  double bias_sum = 0.0;
  for (const double e : range_errors(ranger, params, xy, kCalls)) {
    EXPECT_LE(e, params.outlier_magnitude + 1e-4);
    EXPECT_GE(e, -1e-4);
    if (e > 1e-4) {
      ++outliers;
      bias_sum += e;
    }
  }
  const double trials = kCalls * 4.0;
  const double sd = std::sqrt(trials * 0.2 * 0.8);
  EXPECT_NEAR(outliers, trials * 0.2, 5.0 * sd);
  // Uniform on (0, 2]: mean 1, standard deviation 2/√12.
  EXPECT_NEAR(bias_sum / outliers, 1.0, 5.0 * (2.0 / std::sqrt(12.0)) / std::sqrt(outliers));

  // An NLOS burst: every range biased, then none; an invalid probability changes nothing.
  EXPECT_TRUE(ranger.set_outlier_probability(1.0));
  for (const RangeMeasurement& r : ranger.measure(xy)) EXPECT_GT(r.range_m - truth[r.anchor].range_m, 1e-4);
  EXPECT_TRUE(ranger.set_outlier_probability(0.0));
  EXPECT_FALSE(ranger.set_outlier_probability(std::numeric_limits<double>::quiet_NaN()));
  EXPECT_FALSE(ranger.set_outlier_probability(1.5));
  EXPECT_EQ(ranger.params().outlier_probability, 0.0);
  for (const RangeMeasurement& r : ranger.measure(xy)) EXPECT_NEAR(r.range_m, truth[r.anchor].range_m, 1e-4);
}

TEST(UwbRanger, DeadAndDistantAnchorsGiveNoRangeAndOthersKeepTheirNoise) {
  UwbParams params;
  params.anchors = hall_anchors();
  UwbRanger all(params, 21);
  UwbRanger partial(params, 21);
  const std::array<bool, 4> alive{true, false, true, true};
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d xy(i * 0.5, 10.0);
    const std::vector<RangeMeasurement> full = all.measure(xy);
    const std::vector<RangeMeasurement> some = partial.measure(xy, alive);
    ASSERT_EQ(full.size(), 4U);
    ASSERT_EQ(some.size(), 3U);
    for (const RangeMeasurement& r : some) {
      EXPECT_NE(r.anchor, 1U);
      EXPECT_EQ(r.range_m, full[r.anchor].range_m);
    }
  }

  // A short flag list leaves the anchors beyond it alive.
  const std::array<bool, 2> first_two{false, true};
  for (const RangeMeasurement& r : partial.measure(Eigen::Vector2d(50.0, 20.0), first_two)) EXPECT_NE(r.anchor, 0U);
  EXPECT_EQ(partial.measure(Eigen::Vector2d(50.0, 20.0), first_two).size(), 3U);

  params.max_range = 50.0;
  UwbRanger near(params, 3);
  const Eigen::Vector2d xy(0.0, 0.0);  // 22 m from anchor 0, > 100 m from anchor 2, ~63 m from 1 and 3
  for (int i = 0; i < 50; ++i) {
    const std::vector<RangeMeasurement> r = near.measure(xy);
    ASSERT_EQ(r.size(), 1U);
    EXPECT_EQ(r[0].anchor, 0U);
  }
  EXPECT_TRUE(near.measure(Eigen::Vector2d(std::numeric_limits<double>::quiet_NaN(), 0.0)).empty());
}

TEST(UwbValidate, DefaultsAreValid) {
  EXPECT_NO_THROW(UwbParams{}.validate());
  EXPECT_NO_THROW(UwbEstimatorOptions{}.validate());
}

TEST(UwbValidate, EveryErrorNamesTheKeyTheValueAndTheLimit) {
  const auto with = [](const std::function<void(UwbParams&)>& edit) {
    return [edit] {
      UwbParams p;
      edit(p);
      p.validate("uwb");
    };
  };
  expect_parameter_message(with([](UwbParams& p) { p.anchors.resize(2); }), "uwb.anchors",
                           "2 anchors given, at least 3 are needed to fix a position");
  expect_parameter_message(with([](UwbParams& p) {
                             p.anchors = hall_anchors();
                             p.anchors[2].y() = std::numeric_limits<double>::quiet_NaN();
                           }),
                           "uwb.anchors[2]", "(110, nan, 2.5) is not a finite point");
  expect_parameter_message(
      with([](UwbParams& p) {
        p.anchors = {{0.0, 0.0, 2.0}, {10.0, 0.0, 1.0}, {20.0, 0.0, 3.0}};
      }),
      "uwb.anchors",
      "all 3 anchors lie on one line in the horizontal plane (RMS distance from it 0 m, spread along it "
      "8.16496580928 m, the distance must exceed 0.001 of the spread); the position would be ambiguous");
  expect_parameter_message(with([](UwbParams& p) { p.tag_height = std::numeric_limits<double>::infinity(); }),
                           "uwb.tag_height", "inf is not a finite number");
  expect_parameter_message(with([](UwbParams& p) { p.range_noise_std = 0.0; }), "uwb.range_noise_std",
                           "0 must be greater than 0");
  expect_parameter_message(with([](UwbParams& p) { p.rate = -10.0; }), "uwb.rate", "-10 must be greater than 0");
  expect_parameter_message(with([](UwbParams& p) { p.loss_probability = 1.0; }), "uwb.loss_probability",
                           "1 must be within [0, 1)");
  expect_parameter_message(with([](UwbParams& p) { p.outlier_probability = -0.1; }), "uwb.outlier_probability",
                           "-0.1 must be within [0, 1)");
  expect_parameter_message(with([](UwbParams& p) { p.outlier_magnitude = 0.0; }), "uwb.outlier_magnitude",
                           "0 must be greater than 0");
  expect_parameter_message(with([](UwbParams& p) { p.max_range = -1.0; }), "uwb.max_range",
                           "-1 must be greater than 0");
  expect_parameter_message([] { UwbRanger(UwbParams{.range_noise_std = -0.1}, 1); }, "uwb.range_noise_std",
                           "-0.1 must be greater than 0");
  expect_parameter_message([] { UwbParams{.anchors = {}}.validate("robots[1].uwb"); }, "robots[1].uwb.anchors",
                           "0 anchors given, at least 3 are needed to fix a position");

  const auto options = [](const std::function<void(UwbEstimatorOptions&)>& edit) {
    return [edit] {
      UwbEstimatorOptions o;
      edit(o);
      o.validate();
    };
  };
  expect_parameter_message(options([](UwbEstimatorOptions& o) { o.max_iterations = 0; }),
                           "uwb.estimator.max_iterations", "0 must be at least 1");
  expect_parameter_message(options([](UwbEstimatorOptions& o) { o.step_tolerance = 0.0; }),
                           "uwb.estimator.step_tolerance", "0 must be greater than 0");
  expect_parameter_message(options([](UwbEstimatorOptions& o) { o.min_reciprocal_condition = 0.0; }),
                           "uwb.estimator.min_reciprocal_condition", "0 must be within (0, 1)");
  expect_parameter_message(options([](UwbEstimatorOptions& o) { o.min_reciprocal_condition = 1.0; }),
                           "uwb.estimator.min_reciprocal_condition", "1 must be within (0, 1)");
  expect_parameter_message(options([](UwbEstimatorOptions& o) { o.outlier_confidence = 1.5; }),
                           "uwb.estimator.outlier_confidence", "1.5 must be within (0, 1)");
  expect_parameter_message(options([](UwbEstimatorOptions& o) { o.outlier_confidence = std::nan(""); }),
                           "uwb.estimator.outlier_confidence", "nan is not a finite number");
}

}  // namespace
}  // namespace formation
