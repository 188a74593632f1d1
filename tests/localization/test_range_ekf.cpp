// The range-by-range filter and the Localizer against closed forms and brute force: the Huber update
// is the Gaussian one on clean data, biases converge on biased ranges, a 100 % NLOS burst does not lock
// the filter out, a robot far from where it thinks it is finds itself.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <cmath>
#include <random>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/core/kinematics.hpp"
#include "formation/localization/localizer.hpp"
#include "formation/localization/range_ekf.hpp"
#include "formation/localization/replay.hpp"
#include "support/expect_parameter_error.hpp"

namespace formation {
namespace {

const std::vector<Eigen::Vector3d> kAnchors{{-5.0, -4.0, 2.0}, {6.0, -5.0, 2.5}, {5.0, 6.0, 2.0}, {-6.0, 5.0, 1.5}};

double model_range(const Eigen::VectorXd& x, const RangeModel& m) {
  const double c = std::cos(x(2));
  const double s = std::sin(x(2));
  const Eigen::Vector3d tag(x(0) + c * m.tag.x() - s * m.tag.y(), x(1) + s * m.tag.x() + c * m.tag.y(), m.tag.z());
  return (tag - m.anchor).norm() + (m.bias >= 0 ? x(3 + m.bias) : 0.0);
}

TEST(HuberWeight, IsOneWithinKAndKOverEBeyond) {
  EXPECT_EQ(huber_weight(0.0, 1.345), 1.0);
  EXPECT_EQ(huber_weight(-1.345, 1.345), 1.0);
  EXPECT_DOUBLE_EQ(huber_weight(2.69, 1.345), 0.5);
  EXPECT_DOUBLE_EQ(huber_weight(-13.45, 1.345), 0.1);
}

// On ranges within ±k σ Huber's update is the Gaussian one (k = 1000: no range is ever down-weighted),
// to the bit; on an outlier it moves the state less.
TEST(RangeEkf, HuberUpdateEqualsTheGaussianOneOnCleanData) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 0.02);
  EkfParams gaussian;
  gaussian.huber_k = 1e3;
  RangeEkf a(EkfParams{}, 4, 0.3, 0.0);
  RangeEkf b(gaussian, 4, 0.3, 0.0);
  a.initialize({0.5, -0.2, 0.3}, 0.04 * Eigen::Matrix3d::Identity());
  b.initialize({0.5, -0.2, 0.3}, 0.04 * Eigen::Matrix3d::Identity());
  Eigen::VectorXd truth(7);
  truth << 0.6, -0.1, 0.3, 0.1, 0.2, 0.0, 0.15;
  const Eigen::Vector3d tag(0.2, 0.1, 0.3);
  for (int k = 0; k < 400; ++k) {
    const int anchor = k % 4;
    RangeModel m{tag, kAnchors[static_cast<std::size_t>(anchor)], anchor, 0.0, 0.1};
    m.range = model_range(truth, m) + n(rng);
    const RangeUpdateResult ra = a.update_range(m);
    const RangeUpdateResult rb = b.update_range(m);
    ASSERT_EQ(ra.status, RangeUpdateStatus::accepted) << "range " << k;
    ASSERT_EQ(rb.status, RangeUpdateStatus::accepted);
    ASSERT_EQ(a.full_state(), b.full_state());
    ASSERT_EQ(a.full_covariance(), b.full_covariance());
  }
  RangeModel outlier{tag, kAnchors[0], 0, 0.0, 0.1};
  outlier.range = model_range(truth, outlier) + 0.25;
  const Eigen::VectorXd before = a.full_state();
  EXPECT_EQ(a.update_range(outlier).status, RangeUpdateStatus::downweighted);
  EXPECT_EQ(b.update_range(outlier).status, RangeUpdateStatus::accepted);
  EXPECT_LT((a.full_state() - before).norm(), (b.full_state() - before).norm());
}

// Brute force: the update equals the dense EKF update written out in full, H differentiated numerically,
// biases included.
TEST(RangeEkf, UpdateEqualsTheDenseEkfUpdate) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 100; ++trial) {
    RangeEkf ekf(EkfParams{}, 4, 0.3, 0.0);
    ekf.initialize({3.0 * u(rng), 3.0 * u(rng), 3.0 * u(rng)}, 0.05 * Eigen::Matrix3d::Identity());
    for (int k = 0; k < 3; ++k) {  // correlate the biases with the pose
      static_cast<void>(ekf.update_range(
          {{0.2, -0.1, 0.3},
           kAnchors[static_cast<std::size_t>(k)],
           k,
           model_range(ekf.full_state(), {{0.2, -0.1, 0.3}, kAnchors[static_cast<std::size_t>(k)], k, 0, 0.1}) +
               0.1 * u(rng),
           0.1}));
    }
    const Eigen::VectorXd x = ekf.full_state();
    const Eigen::MatrixXd p = ekf.full_covariance();
    RangeModel m{{0.3 * u(rng), 0.3 * u(rng), 0.2}, kAnchors[static_cast<std::size_t>(trial % 4)], trial % 4, 0.0, 0.1};
    m.range = model_range(x, m) + 0.3 * u(rng);
    Eigen::RowVectorXd h(x.size());
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      Eigen::VectorXd xp = x;
      Eigen::VectorXd xm = x;
      xp(i) += 1e-6;
      xm(i) -= 1e-6;
      h(i) = (model_range(xp, m) - model_range(xm, m)) / 2e-6;
    }
    const double nu = m.range - model_range(x, m);
    const double hph = (h * p * h.transpose())(0);
    const double e = nu / std::sqrt(hph + m.sigma * m.sigma);
    const double w = huber_weight(e, EkfParams{}.huber_k);
    const Eigen::VectorXd k = p * h.transpose() / (hph + m.sigma * m.sigma / w);
    const Eigen::VectorXd expected_x = x + k * nu;
    const Eigen::MatrixXd expected_p = (Eigen::MatrixXd::Identity(x.size(), x.size()) - k * h) * p;

    const RangeUpdateResult r = ekf.update_range(m);
    if (e * e > EkfParams{}.range_gate) {
      EXPECT_EQ(r.status, RangeUpdateStatus::rejected_by_gate);
      continue;
    }
    EXPECT_EQ(r.status, w < 1.0 ? RangeUpdateStatus::downweighted : RangeUpdateStatus::accepted);
    EXPECT_NEAR(r.residual, nu, 1e-12);
    EXPECT_NEAR(r.normalized, e, 1e-6);
    EXPECT_LT((ekf.full_state() - expected_x).norm(), 1e-6);
    EXPECT_LT((ekf.full_covariance() - expected_p).norm(), 1e-6);
  }
}

TEST(RangeEkf, InvalidInputLeavesTheStateUnchanged) {
  RangeEkf ekf(EkfParams{}, 2, 0.3, 0.0);
  ekf.initialize({1.0, 2.0, 0.5}, 0.01 * Eigen::Matrix3d::Identity());
  const auto unchanged = [&](const RangeModel& m) {
    const RangeUpdateResult r = ekf.update_range(m);
    EXPECT_EQ(r.status, RangeUpdateStatus::invalid_input);
    EXPECT_EQ(ekf.pose(), Eigen::Vector3d(1.0, 2.0, 0.5));
    EXPECT_EQ(ekf.covariance(), 0.01 * Eigen::Matrix3d::Identity());
  };
  unchanged({{0, 0, 0}, kAnchors[0], 2, 5.0, 0.1});   // no bias 2
  unchanged({{0, 0, 0}, kAnchors[0], -2, 5.0, 0.1});  // no bias −2
  unchanged({{0, 0, 0}, kAnchors[0], 0, std::nan(""), 0.1});
  unchanged({{0, 0, 0}, kAnchors[0], 0, 5.0, 0.0});
  unchanged({{0, 0, 0}, {1.0, 2.0, 0.0}, 0, 5.0, 0.1});  // the tag on the anchor
  EXPECT_EQ(ekf.predict(1.0, 0.0, -0.1), EkfPredictStatus::invalid_input);
}

// A robot driving a circle among the anchors; each anchor's ranges carry their own bias.
struct Drive {
  std::vector<TimedRange> ranges;
  std::vector<OdometrySample> odometry;
  std::vector<Eigen::Vector3d> poses;  // at the odometry times
};

Drive circle_drive(const std::vector<double>& biases, double noise, double seconds, std::uint64_t seed,
                   double nlos_start = -1.0, double nlos_end = -1.0, double nlos = 0.0) {
  Drive d;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, noise);
  const double v = 0.5;
  const double omega = 0.2;
  const double l = 0.5;
  Eigen::Vector3d pose(0.0, -2.5, 0.0);
  const double dt = 0.01;
  std::size_t round_robin = 0;
  for (int k = 0; k * dt <= seconds; ++k) {
    const double t = k * dt;
    if (k > 0) pose = unicycle_arc_step(pose, v, omega, dt).pose;
    d.odometry.push_back({t, v - omega * l / 2.0, v + omega * l / 2.0});
    d.poses.push_back(pose);
    if (k % 4 == 0) {  // one anchor every 40 ms, one after the other
      const std::size_t a = round_robin++ % kAnchors.size();
      const double truth = (Eigen::Vector3d(pose.x(), pose.y(), 0.3) - kAnchors[a]).norm();
      const double extra = t >= nlos_start && t < nlos_end ? nlos : 0.0;
      d.ranges.push_back({t, a, 0, truth + biases[a] + extra + n(rng)});
    }
  }
  return d;
}

UwbParams test_uwb(bool estimate_bias) {
  UwbParams uwb;
  uwb.anchors = kAnchors;
  uwb.range_noise_std = 0.05;
  uwb.estimate_bias = estimate_bias;
  return uwb;
}

EkfParams ranges_ekf() {
  EkfParams ekf;
  ekf.update = UwbUpdate::ranges;
  return ekf;
}

double final_error(const ReplayResult& r, const Drive& d) {
  const EstimateRow& e = r.estimates.back();
  const Eigen::Vector3d& p = d.poses.back();
  return std::hypot(e.x - p.x(), e.y - p.y());
}

TEST(Localizer, BiasConvergesOnSyntheticBiasedRanges) {
  const std::vector<double> biases{0.25, 0.1, -0.05, 0.3};
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const Drive d = circle_drive(biases, 0.05, 60.0, seed);
    const ReplayResult r = replay_log(test_uwb(true), ranges_ekf(), 0.5, d.poses.front(), d.ranges, d.odometry);
    ASSERT_FALSE(r.estimates.empty());
    for (std::size_t a = 0; a < kAnchors.size(); ++a) {
      EXPECT_NEAR(r.channels[a].bias, biases[a], 0.05) << "anchor " << a << " seed " << seed;
      EXPECT_LT(r.channels[a].bias_std, 0.05);
    }
    EXPECT_LT(final_error(r, d), 0.1);
    // Without the biases in the state the same ranges leave an error of the biases' size.
    const ReplayResult plain = replay_log(test_uwb(false), ranges_ekf(), 0.5, d.poses.front(), d.ranges, d.odometry);
    EXPECT_GT(final_error(plain, d), final_error(r, d));
  }
}

TEST(Localizer, NoLockOutUnderAFullNlosBurst) {
  // Every range 1.5 m long for 3 s: the gate refuses them, the filter re-initialises from a fix, and
  // once the burst ends it is back on the robot.
  const Drive d = circle_drive({0.0, 0.0, 0.0, 0.0}, 0.05, 20.0, 5, 8.0, 11.0, 1.5);
  const ReplayResult r = replay_log(test_uwb(false), ranges_ekf(), 0.5, d.poses.front(), d.ranges, d.odometry);
  EXPECT_GE(r.reinitializations, 1U);
  EXPECT_LT(final_error(r, d), 0.1);
  std::size_t rejected = 0;
  for (const ChannelSummary& c : r.channels) rejected += c.rejected;
  EXPECT_GT(rejected, 0U);
}

TEST(Localizer, FindsItselfWhenItStartsFarFromWhereItThinks) {
  const Drive d = circle_drive({0.0, 0.0, 0.0, 0.0}, 0.05, 10.0, 9);
  const Eigen::Vector3d wrong = d.poses.front() + Eigen::Vector3d(8.0, -6.0, 0.0);
  const ReplayResult r = replay_log(test_uwb(false), ranges_ekf(), 0.5, wrong, d.ranges, d.odometry);
  ASSERT_TRUE(r.first_estimate_time.has_value());
  // The first fix needs one range of three anchors: 3 ranges 40 ms apart.
  EXPECT_LE(*r.first_estimate_time, 0.09);
  EXPECT_LT(final_error(r, d), 0.1);
}

TEST(Localizer, FindsAnUnknownHeadingFromOdometryAndRanges) {
  // Told nothing of its heading (σ = π) and up to 175° off, one tag at the centre: the motion makes it
  // observable, the Huber weights keep the first, badly linearised ranges from throwing the filter off.
  const Drive d = circle_drive({0.0, 0.0, 0.0, 0.0}, 0.05, 30.0, 13);
  EkfParams ekf = ranges_ekf();
  ekf.initial_heading_std = 3.14;
  for (const double off : {-170.0, -90.0, 45.0, 120.0, 175.0}) {
    const Eigen::Vector3d wrong = d.poses.front() + Eigen::Vector3d(0.0, 0.0, deg_to_rad(off));
    const ReplayResult r = replay_log(test_uwb(false), ekf, 0.5, wrong, d.ranges, d.odometry);
    EXPECT_LT(final_error(r, d), 0.1) << off << " deg off";
    EXPECT_LT(std::abs(wrap_angle(r.estimates.back().heading - d.poses.back().z())), deg_to_rad(5.0)) << off;
  }
}

TEST(Localizer, FixModeIsThePoseEkfWithItsFixes) {
  // The robots' default: one fix per round, fused by PoseEkf, re-anchored after 5 refusals.
  UwbParams uwb = test_uwb(false);
  EkfParams ekf;
  Localizer localizer(uwb, ekf, {0.0, 0.0, 0.0});
  PoseEkf pose_ekf(ekf);
  pose_ekf.initialize({0.0, 0.0, 0.0});
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 0.05);
  for (int k = 0; k < 200; ++k) {
    localizer.on_odometry(0.5, 0.1, 0.01);
    static_cast<void>(pose_ekf.predict(0.5, 0.1, 0.01));
    std::vector<RangeMeasurement> ranges;
    const Eigen::Vector3d truth(0.005 * k + (k > 100 ? 3.0 : 0.0), 0.0, 0.3);  // a push at step 100
    for (std::size_t a = 0; a < kAnchors.size(); ++a) ranges.push_back({a, (truth - kAnchors[a]).norm() + n(rng)});
    static_cast<void>(localizer.on_ranges(ranges));
    const UwbFix fix = uwb_fix(uwb, ranges);
    if (pose_ekf.update_position(fix.position, fix.covariance) == EkfUpdateStatus::rejected_by_gate &&
        pose_ekf.consecutive_rejections() >= 5) {
      pose_ekf.reanchor(fix.position, fix.covariance);
    }
    ASSERT_EQ(localizer.pose(), pose_ekf.pose()) << "step " << k;
    ASSERT_EQ(localizer.covariance(), pose_ekf.covariance()) << "step " << k;
  }
  EXPECT_EQ(localizer.reinitializations(), 1U);
}

// The fix of a round alone (the UWB metrics' fix): in ranges mode tag 0's, moved to the body centre along
// its lever arm. On exact ranges from two tags of a body at a random pose it is the body centre; it is
// what the Localizer keeps as its last fix, at the heading its filter holds; in fix mode it is uwb_fix.
TEST(RoundFix, IsTheFirstTagsFixMovedToTheBodyCentre) {
  UwbParams uwb = test_uwb(false);
  uwb.tags = {{0.3, 0.2, 0.4}, {-0.25, -0.1, 0.35}};
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> place(-4.0, 4.0);
  std::uniform_real_distribution<double> turn(-3.1, 3.1);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d body(place(rng), place(rng), turn(rng));
    std::vector<RangeMeasurement> ranges;
    for (std::size_t tag = 0; tag < uwb.tags.size(); ++tag) {
      const Eigen::Vector3d& t = uwb.tags[tag];
      const Eigen::Vector3d at(body.x() + std::cos(body.z()) * t.x() - std::sin(body.z()) * t.y(),
                               body.y() + std::sin(body.z()) * t.x() + std::cos(body.z()) * t.y(), t.z());
      for (std::size_t a = 0; a < kAnchors.size(); ++a) ranges.push_back({a, (at - kAnchors[a]).norm(), tag});
    }
    const UwbFix fix = round_fix(uwb, UwbUpdate::ranges, ranges, body.z());
    ASSERT_EQ(fix.status, UwbStatus::ok);
    EXPECT_NEAR(fix.position.x(), body.x(), 1e-6) << trial;
    EXPECT_NEAR(fix.position.y(), body.y(), 1e-6) << trial;

    Localizer localizer(uwb, ranges_ekf(), body);
    const double heading = localizer.pose().z();
    static_cast<void>(localizer.on_ranges(ranges));
    const UwbFix kept = round_fix(uwb, UwbUpdate::ranges, ranges, heading);
    EXPECT_EQ(localizer.last_fix().position, kept.position) << trial;
    EXPECT_EQ(localizer.last_fix().status, kept.status) << trial;
  }
  const UwbParams centre = test_uwb(false);
  const std::vector<RangeMeasurement> round{{0, 5.0}, {1, 6.0}, {2, 7.5}, {3, 4.0}};
  EXPECT_EQ(round_fix(centre, UwbUpdate::fix, round, 1.0).position, uwb_fix(centre, round).position);
}

TEST(CompareWithTruth, InterpolatesTheTruthAndSummarisesTheErrors) {
  std::vector<TruthSample> truth{{0.0, 0.0, 0.0, 0.0}, {10.0, 10.0, 0.0, 1.0}};
  std::vector<EstimateRow> estimates;
  for (int i = 0; i <= 10; ++i) estimates.push_back({i * 1.0, i * 1.0, 0.1 * i, 0.1 * i, 0, 0, 0});
  estimates.push_back({11.0, 11.0, 0.0, 0.0, 0, 0, 0});  // after the truth: not compared
  const TruthComparison c = compare_with_truth(estimates, truth);
  EXPECT_EQ(c.compared, 11U);
  double squared = 0.0;
  for (int i = 0; i <= 10; ++i) squared += 0.01 * i * i;
  EXPECT_NEAR(c.rmse, std::sqrt(squared / 11.0), 1e-12);
  EXPECT_NEAR(c.median, 0.5, 1e-12);
  EXPECT_NEAR(c.p95, 0.95, 1e-12);
  EXPECT_NEAR(c.max, 1.0, 1e-12);
  ASSERT_TRUE(c.heading_rmse.has_value());
  EXPECT_NEAR(*c.heading_rmse, 0.0, 1e-12);
}

TEST(Localizer, RefusesWhatAFixCannotDo) {
  using test_support::expect_parameter_message;
  UwbParams uwb = test_uwb(false);
  uwb.tags = {{0.1, 0.0, 0.3}};
  expect_parameter_message([&] { validate_localization(uwb, EkfParams{}); }, "uwb.tags",
                           "1 tags, or one off the centre, need ekf.update: ranges (a fix is of one point)");
  uwb.tags.clear();
  uwb.estimate_bias = true;
  expect_parameter_message(
      [&] {
        Localizer(uwb, EkfParams{}, {0, 0, 0});
      },
      "uwb.estimate_bias", "true needs ekf.update: ranges");
  EkfParams ekf = ranges_ekf();
  ekf.huber_k = 0.0;
  expect_parameter_message([&] { ekf.validate(); }, "ekf.huber_k", "0 must be greater than 0");
  ekf = ranges_ekf();
  ekf.reinit_after = 0;
  expect_parameter_message([&] { ekf.validate(); }, "ekf.reinit_after", "0 must be at least 1");
  uwb.estimate_bias = false;
  uwb.tags = {{std::nan(""), 0.0, 0.3}};
  expect_parameter_message([&] { uwb.validate("uwb"); }, "uwb.tags[0]",
                           "(nan, 0, 0.3) is not a point within [-10000, 10000] m");
}

}  // namespace
}  // namespace formation
