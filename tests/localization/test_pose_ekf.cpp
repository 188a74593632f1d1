#include "formation/localization/pose_ekf.hpp"

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <Eigen/Dense>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iostream>
#include <limits>
#include <numbers>
#include <random>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"
#include "formation/localization/localizer.hpp"
#include "formation/localization/uwb.hpp"
#include "support/expect_invalid_argument.hpp"
#include "support/expect_parameter_error.hpp"

namespace formation {
namespace {

using test_support::expect_parameter_message;

constexpr double kDt = 0.01;      // [s] odometry step
constexpr int kStepsPerFix = 10;  // UWB at 10 Hz
constexpr double kPi = std::numbers::pi;

Eigen::Vector3d pose_error(const Eigen::Vector3d& truth, const Eigen::Vector3d& estimate) {
  return {truth.x() - estimate.x(), truth.y() - estimate.y(), wrap_angle(truth.z() - estimate.z())};
}

// The unicycle's closed form for ω ≠ 0, written independently of unicycle_arc_step's chord form.
Eigen::Vector3d closed_form_arc(const Eigen::Vector3d& p, double v, double omega, double t) {
  const double r = v / omega;
  return {p.x() + r * (std::sin(p.z() + omega * t) - std::sin(p.z())),
          p.y() - r * (std::cos(p.z() + omega * t) - std::cos(p.z())), wrap_angle(p.z() + omega * t)};
}

// Brute-force RK4 of ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω.
Eigen::Vector3d rk4(Eigen::Vector3d p, double v, double omega, double t, int steps) {
  const auto f = [&](const Eigen::Vector3d& s) {
    return Eigen::Vector3d(v * std::cos(s.z()), v * std::sin(s.z()), omega);
  };
  const double h = t / steps;
  for (int i = 0; i < steps; ++i) {
    const Eigen::Vector3d k1 = f(p);
    const Eigen::Vector3d k2 = f(p + 0.5 * h * k1);
    const Eigen::Vector3d k3 = f(p + 0.5 * h * k2);
    const Eigen::Vector3d k4 = f(p + h * k3);
    p += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  p.z() = wrap_angle(p.z());
  return p;
}

TEST(UnicycleArc, MatchesTheClosedFormAndABruteForceIntegrator) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> pos(-50.0, 50.0);
  std::uniform_real_distribution<double> heading(-kPi, kPi);
  std::uniform_real_distribution<double> speed(-2.0, 2.0);
  std::uniform_real_distribution<double> rate(-1.5, 1.5);
  std::uniform_real_distribution<double> duration(0.0, 3.0);
  for (int trial = 0; trial < 1000; ++trial) {
    const Eigen::Vector3d p(pos(rng), pos(rng), heading(rng));
    const double v = speed(rng);
    const double omega = rate(rng);
    const double t = duration(rng);
    const ArcStep step = unicycle_arc_step(p, v, omega, t);
    if (std::abs(omega * t) > 1e-3) {
      const Eigen::Vector3d expected = closed_form_arc(p, v, omega, t);
      EXPECT_LT(pose_error(expected, step.pose).norm(), 1e-10) << "trial " << trial;
    }
    EXPECT_GT(step.pose.z(), -kPi);
    EXPECT_LE(step.pose.z(), kPi);
  }
  // Straight and nearly straight motion, where the closed form cancels: against RK4.
  for (const double omega : {0.0, 1e-12, -1e-7, 3e-5, 1e-4, 2.5e-4}) {
    const Eigen::Vector3d p(1.0, -2.0, 0.7);
    const ArcStep step = unicycle_arc_step(p, 1.3, omega, 2.0);
    EXPECT_LT(pose_error(rk4(p, 1.3, omega, 2.0, 2000), step.pose).norm(), 1e-12) << "omega " << omega;
  }
  // Crossing ±π wraps the heading.
  const ArcStep wrapped = unicycle_arc_step(Eigen::Vector3d(0.0, 0.0, 3.1), 1.0, 1.0, 0.1);
  EXPECT_NEAR(wrapped.pose.z(), 3.2 - 2.0 * kPi, 1e-12);
}

TEST(UnicycleArc, JacobiansMatchCentralDifferences) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> heading(-kPi, kPi);
  std::uniform_real_distribution<double> speed(-2.0, 2.0);
  constexpr double h = 1e-6;
  // Rates on both sides of the series switch (|ω·dt/2| = 1e-4) as well as ordinary and zero ones.
  for (const double omega : {0.0, 1.9e-3, 2.1e-3, -0.4, 1.2, 3.0}) {
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::Vector3d p(3.0, -4.0, heading(rng));
      const double v = speed(rng);
      const double dt = 0.1;
      const ArcStep step = unicycle_arc_step(p, v, omega, dt);
      Eigen::Matrix3d f_numeric;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d d = h * Eigen::Vector3d::Unit(k);
        f_numeric.col(k) =
            pose_error(unicycle_arc_step(p + d, v, omega, dt).pose, unicycle_arc_step(p - d, v, omega, dt).pose) /
            (2.0 * h);
      }
      Eigen::Matrix<double, 3, 2> g_numeric;
      g_numeric.col(0) =
          pose_error(unicycle_arc_step(p, v + h, omega, dt).pose, unicycle_arc_step(p, v - h, omega, dt).pose) /
          (2.0 * h);
      g_numeric.col(1) =
          pose_error(unicycle_arc_step(p, v, omega + h, dt).pose, unicycle_arc_step(p, v, omega - h, dt).pose) /
          (2.0 * h);
      EXPECT_LT((step.F - f_numeric).norm(), 1e-8) << "omega " << omega;
      EXPECT_LT((step.G - g_numeric).norm(), 1e-8) << "omega " << omega;
    }
  }
}

TEST(PoseEkf, NoiselessPredictFollowsTheArcAndTransportsTheCovariance) {
  EkfParams params;
  params.speed_noise_std = 0.0;
  params.yaw_rate_noise_std = 0.0;
  PoseEkf ekf(params);
  const Eigen::Vector3d start(5.0, -3.0, 2.8);
  const Eigen::Matrix3d p0 = Eigen::Vector3d(0.04, 0.09, 0.01).asDiagonal();
  ekf.initialize(start, p0);
  const double v = 1.2;
  const double omega = 0.25;
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(ekf.predict(v, omega, kDt), EkfPredictStatus::ok);
  const Eigen::Vector3d expected = closed_form_arc(start, v, omega, 1000 * kDt);
  EXPECT_LT(pose_error(expected, ekf.pose()).norm(), 1e-9);
  // Without process noise, P is carried by the Jacobian of the whole displacement.
  Eigen::Matrix3d f_total = Eigen::Matrix3d::Identity();
  f_total(0, 2) = -(expected.y() - start.y());
  f_total(1, 2) = expected.x() - start.x();
  EXPECT_LT((ekf.covariance() - f_total * p0 * f_total.transpose()).norm(), 1e-9);
}

// predict() writes F·P·Fᵀ + G·Q·Gᵀ out entry by entry for the arc step's sparse F and G: it agrees with the
// dense products to rounding for random covariances, speeds and steps.
TEST(PoseEkf, PredictedCovarianceMatchesTheDenseProducts) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  EkfParams params;
  const Eigen::Vector2d q(params.speed_noise_std * params.speed_noise_std,
                          params.yaw_rate_noise_std * params.yaw_rate_noise_std);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Matrix3d a = Eigen::Matrix3d::NullaryExpr([&] { return u(rng); });
    const Eigen::Matrix3d p0 = a * a.transpose() + 1e-3 * Eigen::Matrix3d::Identity();
    const Eigen::Vector3d start(50.0 * u(rng), 50.0 * u(rng), kPi * u(rng));
    const double v = 2.0 * u(rng);
    const double omega = 3.0 * u(rng);
    const double dt = 0.05 * (1.0 + u(rng));
    PoseEkf ekf(params);
    ekf.initialize(start, p0);
    ASSERT_EQ(ekf.predict(v, omega, dt), EkfPredictStatus::ok);
    const ArcStep step = unicycle_arc_step(start, v, omega, dt);
    const Eigen::Matrix3d expected = step.F * p0 * step.F.transpose() + step.G * q.asDiagonal() * step.G.transpose();
    EXPECT_LT((ekf.covariance() - expected).norm(), 1e-13 * expected.norm()) << "trial " << trial;
    EXPECT_EQ(ekf.covariance(), ekf.covariance().transpose());
  }
}

TEST(PoseEkf, UpdateMatchesTheInformationForm) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  EkfParams params;
  params.gate = 1e9;
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Matrix3d a;
    Eigen::Matrix2d b;
    for (int i = 0; i < 9; ++i) a(i / 3, i % 3) = n(rng);
    for (int i = 0; i < 4; ++i) b(i / 2, i % 2) = n(rng);
    const Eigen::Matrix3d p = a * a.transpose() + 0.1 * Eigen::Matrix3d::Identity();
    const Eigen::Matrix2d r = b * b.transpose() + 0.1 * Eigen::Matrix2d::Identity();
    const Eigen::Vector3d x(n(rng), n(rng), 0.3 * n(rng));
    const Eigen::Vector2d z(n(rng), n(rng));

    PoseEkf ekf(params);
    ekf.initialize(x, p);
    ASSERT_EQ(ekf.update_position(z, r), EkfUpdateStatus::accepted);

    Eigen::Matrix<double, 2, 3> h = Eigen::Matrix<double, 2, 3>::Zero();
    h.leftCols<2>().setIdentity();
    const Eigen::Matrix3d p_post = (p.inverse() + h.transpose() * r.inverse() * h).inverse();
    const Eigen::Vector3d x_post = x + p_post * h.transpose() * r.inverse() * (z - x.head<2>());
    EXPECT_LT((ekf.covariance() - p_post).norm(), 1e-9 * p_post.norm()) << "trial " << trial;
    EXPECT_LT(pose_error(x_post, ekf.pose()).norm(), 1e-9) << "trial " << trial;
  }
}

// A seeded random drive through the default UWB hall with noisy odometry at 100 Hz and UWB fixes at
// 10 Hz, the filter given exactly the noise it faces.
struct DriveResult {
  std::vector<double> nees;  // at each fix, after the update
  double ekf_position_sq = 0.0;
  double uwb_position_sq = 0.0;
  int fixes = 0;
  std::vector<double> heading_error;  // |θ error| at each fix
};

// Fixes rejected in a row after which the caller re-anchors the filter on UWB, as the robot agent does.
constexpr int kRejectionsBeforeReanchor = 5;

DriveResult drive(std::uint64_t seed, double seconds, const Eigen::Vector3d& initial_offset,
                  const Eigen::Matrix3d& initial_cov, const EkfParams& params, bool reanchor = false) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> speed(0.5, 1.5);
  std::uniform_real_distribution<double> rate(-0.3, 0.3);
  const UwbParams uwb;
  UwbRanger ranger(uwb, seed + 1000);

  Eigen::Vector3d truth(20.0, 10.0, 0.4);
  PoseEkf ekf(params);
  ekf.initialize(truth + initial_offset, initial_cov);
  DriveResult out;
  double v = speed(rng);
  double omega = rate(rng);
  const int steps = static_cast<int>(seconds / kDt);
  for (int k = 1; k <= steps; ++k) {
    if (k % 200 == 0) {
      v = speed(rng);
      omega = rate(rng);
    }
    // Steer back toward the middle of the hall so that the drive stays among the anchors.
    const Eigen::Vector2d to_centre = Eigen::Vector2d(50.0, 20.0) - truth.head<2>();
    const double steer = to_centre.norm() > 30.0
                             ? std::clamp(wrap_angle(std::atan2(to_centre.y(), to_centre.x()) - truth.z()), -0.5, 0.5)
                             : 0.0;
    const double w = omega + steer;
    truth = unicycle_arc_step(truth, v, w, kDt).pose;
    EXPECT_EQ(ekf.predict(v + params.speed_noise_std * n(rng), w + params.yaw_rate_noise_std * n(rng), kDt),
              EkfPredictStatus::ok);
    if (k % kStepsPerFix != 0) continue;
    const std::vector<RangeMeasurement> ranges = ranger.measure(truth.head<2>());
    const UwbFix fix = estimate_position(uwb.anchors, ranges, uwb.tag_height, uwb.range_noise_std);
    if (fix.status != UwbStatus::ok) continue;
    if (ekf.update_position(fix.position, fix.covariance) == EkfUpdateStatus::rejected_by_gate && reanchor &&
        ekf.consecutive_rejections() >= kRejectionsBeforeReanchor) {
      ekf.reanchor(fix.position, fix.covariance);
    }
    const Eigen::Vector3d e = pose_error(truth, ekf.pose());
    out.nees.push_back(e.dot(ekf.covariance().inverse() * e));
    out.ekf_position_sq += e.head<2>().squaredNorm();
    out.uwb_position_sq += (fix.position - truth.head<2>()).squaredNorm();
    out.heading_error.push_back(std::abs(e.z()));
    ++out.fixes;
  }
  return out;
}

TEST(PoseEkf, RandomDriveIsConsistentAndBeatsUwbAlone) {
  constexpr int kRuns = 10;
  constexpr double kSeconds = 60.0;
  const EkfParams params;
  const Eigen::Matrix3d p0 = Eigen::Vector3d(0.25, 0.25, 0.01).asDiagonal();
  std::mt19937_64 rng(99);
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Matrix3d l0 = p0.llt().matrixL();
  double nees_sum = 0.0;
  int nees_count = 0;
  double ekf_sq = 0.0;
  double uwb_sq = 0.0;
  int fixes = 0;
  for (int run = 0; run < kRuns; ++run) {
    // The initial error is drawn from the covariance the filter is told, as consistency requires.
    const Eigen::Vector3d offset = l0 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    const DriveResult r = drive(static_cast<std::uint64_t>(run), kSeconds, offset, p0, params);
    for (const double value : r.nees) nees_sum += value;
    nees_count += static_cast<int>(r.nees.size());
    ekf_sq += r.ekf_position_sq;
    uwb_sq += r.uwb_position_sq;
    fixes += r.fixes;
  }
  ASSERT_EQ(fixes, kRuns * static_cast<int>(kSeconds * 10.0));
  const double mean_nees = nees_sum / nees_count;
  // Generous: the two-sided 99.9 % interval of the mean of kRuns independent 3-dof NEES at one time;
  // averaging over time as well only narrows the true spread.
  const double low = chi_square_quantile(0.0005, 3 * kRuns) / kRuns;
  const double high = chi_square_quantile(0.9995, 3 * kRuns) / kRuns;
  const double ekf_rmse = std::sqrt(ekf_sq / fixes);
  const double uwb_rmse = std::sqrt(uwb_sq / fixes);
  std::cout << "average NEES " << mean_nees << " (bound [" << low << ", " << high << "]), position RMSE EKF "
            << ekf_rmse << " m, UWB alone " << uwb_rmse << " m\n";
  EXPECT_GT(mean_nees, low);
  EXPECT_LT(mean_nees, high);
  EXPECT_LT(ekf_rmse, 0.8 * uwb_rmse);
}

// Seconds after which the heading error stays below 5°.
double heading_settle_time(const DriveResult& r) {
  std::size_t last_bad = 0;
  for (std::size_t i = 0; i < r.heading_error.size(); ++i) {
    if (r.heading_error[i] > deg_to_rad(5.0)) last_bad = i + 1;
  }
  return static_cast<double>(last_bad) * kStepsPerFix * kDt;
}

TEST(PoseEkf, WrongInitialHeadingConvergesWhileMoving) {
  // Placed roughly: 0.5 m per axis, and an initial heading std of 1 rad covers a 60° error.
  const EkfParams params{.initial_position_std = 0.5, .initial_heading_std = 1.0};
  const Eigen::Matrix3d p0 = Eigen::Vector3d(params.initial_position_std * params.initial_position_std,
                                             params.initial_position_std * params.initial_position_std,
                                             params.initial_heading_std * params.initial_heading_std)
                                 .asDiagonal();
  constexpr int kSeeds = 10;
  constexpr double kSeconds = 20.0;
  int plain_converged = 0;
  double worst_settle = 0.0;
  double sum_settle = 0.0;
  for (const double offset_deg : {60.0, -60.0}) {
    for (std::uint64_t seed = 0; seed < kSeeds; ++seed) {
      const Eigen::Vector3d offset(0.0, 0.0, deg_to_rad(offset_deg));
      // Alone, the filter can lock itself out: an early, noise-driven heading update leaves it
      // confident and wrong, and the gate then refuses every fix.
      const DriveResult plain = drive(seed + 50, kSeconds, offset, p0, params);
      if (heading_settle_time(plain) < 10.0) ++plain_converged;
      const DriveResult r = drive(seed + 50, kSeconds, offset, p0, params, true);
      ASSERT_FALSE(r.heading_error.empty());
      const double settle = heading_settle_time(r);
      worst_settle = std::max(worst_settle, settle);
      sum_settle += settle;
      EXPECT_LT(settle, 10.0) << offset_deg << " deg, seed " << seed;
      EXPECT_LT(r.heading_error.back(), deg_to_rad(2.0)) << offset_deg << " deg, seed " << seed;
    }
  }
  std::cout << "60 deg initial heading error: below 5 deg after " << sum_settle / (2 * kSeeds) << " s on average, "
            << worst_settle << " s at worst; without re-anchoring " << plain_converged << " of " << 2 * kSeeds
            << " converge\n";
  EXPECT_GE(plain_converged, 2 * kSeeds * 9 / 10);
}

TEST(PoseEkf, ReanchorTakesTheFixKeepsTheHeadingAndRestoresItsUncertainty) {
  EkfParams params;
  PoseEkf ekf(params);
  const double initial_variance = params.initial_heading_std * params.initial_heading_std;
  const Eigen::Matrix2d fix_covariance = Eigen::Vector2d(0.01, 0.02).asDiagonal();
  // Confident about its heading: the variance goes back up to the initial one.
  ekf.initialize(Eigen::Vector3d(10.0, 5.0, 0.3), Eigen::Vector3d(0.01, 0.01, 1e-6).asDiagonal());
  ekf.reanchor({14.0, 2.0}, fix_covariance);
  EXPECT_EQ(ekf.pose(), Eigen::Vector3d(14.0, 2.0, 0.3));
  EXPECT_EQ((ekf.covariance().topLeftCorner<2, 2>()), fix_covariance);
  EXPECT_EQ(ekf.covariance()(2, 2), initial_variance);
  EXPECT_EQ((ekf.covariance().col(2).head<2>()), Eigen::Vector2d::Zero());
  EXPECT_EQ(ekf.consecutive_rejections(), 0);
  // Already less sure than initially: it stays so.
  ekf.initialize(Eigen::Vector3d(10.0, 5.0, 0.3), Eigen::Vector3d(0.01, 0.01, 4.0 * initial_variance).asDiagonal());
  ekf.reanchor({14.0, 2.0}, fix_covariance);
  EXPECT_EQ(ekf.covariance()(2, 2), 4.0 * initial_variance);
}

TEST(PoseEkf, GateRejectsAFiveMetreOutlierAndCountsRejections) {
  PoseEkf ekf;
  ekf.initialize(Eigen::Vector3d(10.0, 5.0, 0.3), Eigen::Vector3d(0.01, 0.01, 0.001).asDiagonal());
  const Eigen::Matrix2d r = 0.005 * Eigen::Matrix2d::Identity();  // a UWB fix's covariance, ~7 cm
  for (int i = 0; i < 10; ++i) {
    ASSERT_EQ(ekf.predict(1.0, 0.0, kDt), EkfPredictStatus::ok);
  }
  const Eigen::Vector3d before = ekf.pose();
  const Eigen::Matrix3d cov_before = ekf.covariance();
  EXPECT_EQ(ekf.update_position(before.head<2>() + Eigen::Vector2d(3.0, 4.0), r), EkfUpdateStatus::rejected_by_gate);
  EXPECT_EQ(ekf.pose(), before);
  EXPECT_EQ(ekf.covariance(), cov_before);
  EXPECT_EQ(ekf.consecutive_rejections(), 1);
  // 25 m² over S ≈ 0.015 m² per axis.
  EXPECT_GT(ekf.last_innovation_distance(), 1000.0);
  EXPECT_EQ(ekf.update_position(before.head<2>() + Eigen::Vector2d(0.05, -0.05), r), EkfUpdateStatus::accepted);
  EXPECT_EQ(ekf.consecutive_rejections(), 0);
  EXPECT_LT(ekf.covariance().trace(), cov_before.trace());
}

TEST(PoseEkf, InvalidInputLeavesTheStateUntouched) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  PoseEkf ekf;
  ekf.initialize(Eigen::Vector3d(1.0, 2.0, 0.5));
  const Eigen::Vector3d pose = ekf.pose();
  const Eigen::Matrix3d cov = ekf.covariance();
  const Eigen::Matrix2d r = 0.01 * Eigen::Matrix2d::Identity();
  EXPECT_EQ(ekf.update_position(Eigen::Vector2d(nan, 2.0), r), EkfUpdateStatus::invalid_input);
  EXPECT_EQ(ekf.update_position(Eigen::Vector2d(1.0, inf), r), EkfUpdateStatus::invalid_input);
  Eigen::Matrix2d bad_r = r;
  bad_r(0, 1) = nan;
  EXPECT_EQ(ekf.update_position(Eigen::Vector2d(1.0, 2.0), bad_r), EkfUpdateStatus::invalid_input);
  EXPECT_EQ(ekf.update_position(Eigen::Vector2d(1.0, 2.0), -r), EkfUpdateStatus::invalid_input);
  // A positive diagonal is not enough: this R has the eigenvalues 0.03 and −0.01.
  Eigen::Matrix2d indefinite_r;
  indefinite_r << 0.01, 0.02, 0.02, 0.01;
  EXPECT_EQ(ekf.update_position(Eigen::Vector2d(1.0, 2.0), indefinite_r), EkfUpdateStatus::invalid_input);
  EXPECT_EQ(ekf.predict(nan, 0.0, kDt), EkfPredictStatus::invalid_input);
  EXPECT_EQ(ekf.predict(1.0, inf, kDt), EkfPredictStatus::invalid_input);
  EXPECT_EQ(ekf.predict(1.0, 0.0, nan), EkfPredictStatus::invalid_input);
  EXPECT_EQ(ekf.predict(1.0, 0.0, -kDt), EkfPredictStatus::invalid_input);
  ekf.initialize(Eigen::Vector3d(nan, 0.0, 0.0));
  ekf.initialize(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Constant(nan));
  EXPECT_EQ(ekf.pose(), pose);
  EXPECT_EQ(ekf.covariance(), cov);
  // A zero R (a perfect fix) is valid: the prior keeps the innovation covariance positive definite.
  EXPECT_EQ(ekf.update_position(Eigen::Vector2d(1.01, 2.0), Eigen::Matrix2d::Zero()), EkfUpdateStatus::accepted);
  EXPECT_NEAR(ekf.pose().x(), 1.01, 1e-12);
}

TEST(PoseEkf, StartsAtTheOriginWithTheInitialDeviations) {
  EkfParams params;
  params.initial_position_std = 2.0;
  params.initial_heading_std = 0.5;
  const PoseEkf ekf(params);
  EXPECT_EQ(ekf.pose(), Eigen::Vector3d::Zero());
  EXPECT_EQ(ekf.covariance(), Eigen::Matrix3d(Eigen::Vector3d(4.0, 4.0, 0.25).asDiagonal()));
  PoseEkf wrapped(params);
  wrapped.initialize(Eigen::Vector3d(0.0, 0.0, 3.0 * kPi));
  EXPECT_NEAR(wrapped.pose().z(), kPi, 1e-12);
}

TEST(EkfValidate, DefaultsAreValidAndEveryErrorIsNamed) {
  EXPECT_NO_THROW(EkfParams{}.validate());
  EXPECT_NEAR(EkfParams{}.gate, chi_square_quantile(0.999, 2), 1e-9);
  const auto with = [](const std::function<void(EkfParams&)>& edit) {
    return [edit] {
      EkfParams p;
      edit(p);
      p.validate();
    };
  };
  expect_parameter_message(with([](EkfParams& p) { p.speed_noise_std = -0.1; }), "ekf.speed_noise_std",
                           "-0.1 must be at least 0");
  expect_parameter_message(with([](EkfParams& p) { p.yaw_rate_noise_std = std::nan(""); }), "ekf.yaw_rate_noise_std",
                           "nan is not a finite number");
  expect_parameter_message(with([](EkfParams& p) { p.initial_position_std = 0.0; }), "ekf.initial_position_std",
                           "0 must be greater than 0");
  expect_parameter_message(with([](EkfParams& p) { p.initial_heading_std = -1.0; }), "ekf.initial_heading_std",
                           "-1 must be greater than 0");
  expect_parameter_message(with([](EkfParams& p) { p.gate = 0.0; }), "ekf.gate", "0 must be greater than 0");
  expect_parameter_message([] { PoseEkf ekf(EkfParams{.gate = -2.0}); }, "ekf.gate", "-2 must be greater than 0");
}

std::uint64_t bits(double value) { return std::bit_cast<std::uint64_t>(value); }

// A filter anywhere, with a random covariance (A·Aᵀ plus a floor) and random noise, and its odometry: turn
// rates on both sides of the arc's series switch, some speeds not finite (predict()'s invalid input).
struct PredictCase {
  PoseEkf filter;
  Eigen::Vector2d speed;
};

std::vector<PredictCase> random_predict_cases(std::mt19937_64& rng, std::size_t count) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<PredictCase> cases;
  for (std::size_t i = 0; i < count; ++i) {
    EkfParams params;
    params.speed_noise_std = 0.2 * unit(rng);
    params.yaw_rate_noise_std = 0.1 * unit(rng);
    PoseEkf filter(params);
    const Eigen::Matrix3d a = Eigen::Matrix3d::NullaryExpr([&] { return unit(rng) - 0.5; });
    filter.initialize({200.0 * unit(rng) - 100.0, 200.0 * unit(rng) - 100.0, 2.0 * kPi * unit(rng) - kPi},
                      a * a.transpose() + 1e-6 * Eigen::Matrix3d::Identity());
    const double omega = (i % 3 == 0 ? 1e-3 : 10.0) * (2.0 * unit(rng) - 1.0);
    Eigen::Vector2d speed(4.0 * unit(rng) - 2.0, omega);
    if (i % 17 == 5) speed.x() = std::numeric_limits<double>::quiet_NaN();
    if (i % 19 == 7) speed.y() = std::numeric_limits<double>::infinity();
    cases.push_back({filter, speed});
  }
  return cases;
}

void expect_same_filter(const PoseEkf& actual, const PoseEkf& expected, const std::string& where) {
  for (int r = 0; r < 3; ++r) {
    ASSERT_EQ(bits(actual.pose()(r)), bits(expected.pose()(r))) << where << ", pose " << r;
    for (int c = 0; c < 3; ++c) {
      ASSERT_EQ(bits(actual.covariance()(r, c)), bits(expected.covariance()(r, c))) << where << ", P " << r << c;
    }
  }
}

// The simulator's way (PoseEkf::predict over a chunk's filters) is predict() filter by filter to the bit, on
// every instruction set the kernel is compiled for (whatever its vector width), for a count that is no
// multiple of any width and for any split of the arrays; refused inputs leave their filter as it was.
TEST(PoseEkf, PredictionOverArraysGivesEachFiltersBitsOnEveryInstructionSet) {
  constexpr std::size_t kCount = 151;  // more than one block of 64
  constexpr double kStep = 0.05;
  std::mt19937_64 rng(31);
  const std::vector<PredictCase> cases = random_predict_cases(rng, kCount);
  std::vector<PoseEkf> expected;
  std::vector<Eigen::Vector2d> speeds;
  for (const PredictCase& c : cases) {
    expected.push_back(c.filter);
    const EkfPredictStatus status = expected.back().predict(c.speed.x(), c.speed.y(), kStep);
    EXPECT_EQ(status == EkfPredictStatus::ok, c.speed.allFinite());
    speeds.push_back(c.speed);
  }
  const std::vector<int64_t> targets = hwy::SupportedAndGeneratedTargets();
  ASSERT_GE(targets.size(), 2U) << "one instruction set only: nothing to compare";
  for (const int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    std::vector<PoseEkf> all, split, one;
    for (const PredictCase& c : cases) {
      all.push_back(c.filter);
      split.push_back(c.filter);
      one.push_back(c.filter);
    }
    std::vector<PoseEkf*> all_ptr, split_ptr;
    for (std::size_t i = 0; i < kCount; ++i) {
      all_ptr.push_back(&all[i]);
      split_ptr.push_back(&split[i]);
      static_cast<void>(one[i].predict(speeds[i].x(), speeds[i].y(), kStep));
    }
    PoseEkf::predict(all_ptr, speeds, kStep);
    constexpr std::size_t kSplit = 70;
    PoseEkf::predict(std::span(split_ptr).first(kSplit), std::span(speeds).first(kSplit), kStep);
    PoseEkf::predict(std::span(split_ptr).subspan(kSplit), std::span(speeds).subspan(kSplit), kStep);
    for (std::size_t i = 0; i < kCount; ++i) {
      const std::string where = std::string(hwy::TargetName(target)) + ", filter " + std::to_string(i);
      expect_same_filter(all[i], expected[i], where + " (all)");
      expect_same_filter(split[i], expected[i], where + " (split)");
      expect_same_filter(one[i], expected[i], where + " (one)");
    }
    // The arc step on its own is the same kernel: the same bits on every target.
    for (std::size_t i = 0; i < kCount; ++i) {
      if (!cases[i].speed.allFinite()) continue;
      const ArcStep step = unicycle_arc_step(cases[i].filter.pose(), speeds[i].x(), speeds[i].y(), kStep);
      for (int r = 0; r < 3; ++r) ASSERT_EQ(bits(step.pose(r)), bits(expected[i].pose()(r))) << hwy::TargetName(target);
    }
  }
  hwy::SetSupportedTargetsForTest(0);
}

TEST(PoseEkf, PredictionOverArraysRefusesMismatchedArraysAndABadStep) {
  PoseEkf filter;
  filter.initialize({1.0, 2.0, 0.3});
  PoseEkf* const filters[]{&filter};
  const Eigen::Vector2d speeds[]{{1.0, 0.5}, {1.0, 0.5}};
  test_support::expect_invalid_argument([&] { PoseEkf::predict(filters, speeds, 0.1); },
                                        "PoseEkf::predict: arrays of one size (1 filters, 2 speeds)");
  Localizer localizer(UwbParams{}, EkfParams{}, {1.0, 2.0, 0.3});
  Localizer* const localizers[]{&localizer};
  test_support::expect_invalid_argument([&] { Localizer::on_odometry(localizers, speeds, 0.1); },
                                        "Localizer::on_odometry: arrays of one size (1 localizers, 2 speeds)");
  const PoseEkf before = filter;
  for (const double dt : {-0.1, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    PoseEkf::predict(filters, std::span(speeds).first(1), dt);
    expect_same_filter(filter, before, "dt " + std::to_string(dt));
  }
}

}  // namespace
}  // namespace formation
