// The simulator's range errors fitted to real data: per-anchor bias, the exponential NLOS tail and the
// round-robin schedule, against closed forms; their refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "formation/localization/localizer.hpp"
#include "formation/localization/uwb.hpp"
#include "support/expect_parameter_error.hpp"

namespace formation {
namespace {

UwbParams quiet() {
  UwbParams p;
  p.range_noise_std = 1e-9;
  return p;
}

TEST(UwbErrors, AnchorBiasIsAddedToEachAnchorsRanges) {
  UwbParams p = quiet();
  p.anchor_bias = {0.1, 0.2, -0.05, 0.3};
  UwbRanger ranger(p, 3);
  const Eigen::Vector2d xy(10.0, -5.0);
  const std::vector<RangeMeasurement> ranges = ranger.measure(xy);
  ASSERT_EQ(ranges.size(), 4U);
  for (const RangeMeasurement& r : ranges) {
    const double distance = (Eigen::Vector3d(xy.x(), xy.y(), p.tag_height) - p.anchors[r.anchor]).norm();
    EXPECT_NEAR(r.range_m - distance, p.anchor_bias[r.anchor], 1e-7);
  }
}

TEST(UwbErrors, ExponentialOutliersHaveTheirMean) {
  UwbParams p = quiet();
  p.outlier_probability = 1.0 - 1e-12;
  p.outlier_distribution = OutlierDistribution::exponential;
  p.outlier_magnitude = 0.3;
  UwbRanger ranger(p, 5);
  const Eigen::Vector2d xy(20.0, 0.0);
  double sum = 0.0;
  double squares = 0.0;
  int n = 0;
  for (int k = 0; k < 5000; ++k) {
    for (const RangeMeasurement& r : ranger.measure(xy)) {
      const double extra = r.range_m - (Eigen::Vector3d(xy.x(), xy.y(), p.tag_height) - p.anchors[r.anchor]).norm();
      EXPECT_GE(extra, -1e-7);
      sum += extra;
      squares += extra * extra;
      ++n;
    }
  }
  const double mean = sum / n;
  // An exponential's mean and standard deviation are both its scale; 2·10⁴ draws give the mean to 0.7 %.
  EXPECT_NEAR(mean, 0.3, 0.3 * 0.025);
  EXPECT_NEAR(std::sqrt(squares / n - mean * mean), 0.3, 0.3 * 0.05);
}

TEST(UwbErrors, RoundRobinRangesOneAnchorPerCallInTurnPerTag) {
  UwbParams p = quiet();
  p.schedule = UwbSchedule::round_robin;
  UwbRanger ranger(p, 1);
  const bool alive[]{true, true, true, true};
  for (std::size_t k = 0; k < 10; ++k) {
    const std::vector<RangeMeasurement> tag0 = ranger.measure_tag({1.0, 2.0, 0.3}, 0, alive);
    const std::vector<RangeMeasurement> tag1 = ranger.measure_tag({1.0, 2.5, 0.3}, 1, alive);
    ASSERT_EQ(tag0.size(), 1U);
    ASSERT_EQ(tag1.size(), 1U);
    EXPECT_EQ(tag0[0].anchor, k % 4);
    EXPECT_EQ(tag1[0].anchor, k % 4);
    EXPECT_EQ(tag1[0].tag, 1U);
  }
}

TEST(UwbErrors, RefusesWhatCannotBeSimulated) {
  using test_support::expect_parameter_message;
  UwbParams p;
  p.anchor_bias = {0.1, 0.2};
  expect_parameter_message([&] { p.validate("uwb"); }, "uwb.anchor_bias",
                           "2 biases for 4 anchors: give one per anchor, or none");
  p.anchor_bias.clear();
  p.schedule = UwbSchedule::round_robin;
  expect_parameter_message([&] { validate_localization(p, EkfParams{}); }, "uwb.schedule",
                           "round_robin needs ekf.update: ranges (a fix needs three ranges at once)");
  EkfParams ranges;
  ranges.update = UwbUpdate::ranges;
  EXPECT_NO_THROW(validate_localization(p, ranges));
}

}  // namespace
}  // namespace formation
