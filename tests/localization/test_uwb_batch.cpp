// The UWB fix over arrays of range sets (estimate_positions, Localizer's and RobotAgent's array on_ranges)
// against the fix of one set at a time, to the bit, on every instruction set its kernel is compiled for.
#include <gtest/gtest.h>
#include <hwy/highway.h>
#include <hwy/targets.h>

#include <bit>
#include <cstdint>
#include <limits>
#include <random>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/control/robot_agent.hpp"
#include "formation/localization/localizer.hpp"
#include "formation/localization/uwb.hpp"
#include "support/expect_invalid_argument.hpp"

namespace formation {
namespace {

std::uint64_t bits(double value) { return std::bit_cast<std::uint64_t>(value); }

void expect_same_fix(const UwbFix& actual, const UwbFix& expected, const std::string& where) {
  ASSERT_EQ(actual.status, expected.status) << where;
  ASSERT_EQ(actual.ranges_used, expected.ranges_used) << where;
  ASSERT_EQ(actual.rejected, expected.rejected) << where;
  ASSERT_EQ(actual.iterations, expected.iterations) << where;
  for (int r = 0; r < 2; ++r) {
    ASSERT_EQ(bits(actual.position(r)), bits(expected.position(r))) << where << ", position " << r;
    for (int c = 0; c < 2; ++c) {
      ASSERT_EQ(bits(actual.covariance(r, c)), bits(expected.covariance(r, c))) << where << ", covariance " << r << c;
    }
  }
}

// Seven anchors of a hall and rounds of ranges from tags anywhere in and around it: noise, lost ranges (so
// that one batch mixes sets of 2 to 7 ranges), gross outliers (the outlier search), exact ranges (a solve that
// stops on its first step), ranges far too short (a step that never lowers the cost), ranges to three anchors
// on one line (degenerate), a tag on top of an anchor, non-finite ranges and unknown anchors.
const std::vector<Eigen::Vector3d> kAnchors{{-20.0, -65.0, 3.0}, {120.0, -65.0, 3.0}, {120.0, 55.0, 3.0},
                                            {-20.0, 55.0, 3.0},  {50.0, -70.0, 8.0},  {50.0, 60.0, 1.0},
                                            {-20.0, -5.0, 2.0}};
constexpr double kTagHeight = 0.3;
constexpr double kSigma = 0.1;

std::vector<std::vector<RangeMeasurement>> random_rounds(std::mt19937_64& rng, std::size_t count) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<std::vector<RangeMeasurement>> rounds(count);
  for (std::size_t k = 0; k < count; ++k) {
    Eigen::Vector3d tag(260.0 * unit(rng) - 80.0, 240.0 * unit(rng) - 120.0, kTagHeight);
    if (k % 41 == 3) tag.head<2>() = kAnchors[1].head<2>();
    const double noise = k % 13 == 0 ? 0.0 : kSigma;
    for (std::size_t a = 0; a < kAnchors.size(); ++a) {
      if (k % 3 != 0 && unit(rng) < 0.15) continue;
      if (k % 23 == 4 && a != 0 && a != 3 && a != 6) continue;
      double range = (tag - kAnchors[a]).norm() + noise * normal(rng);
      if (k % 7 == 2 && a == k % kAnchors.size()) range += 5.0 + 20.0 * unit(rng);
      if (k % 29 == 11) range *= 0.2;
      rounds[k].push_back({a, range, 0});
    }
    if (k % 31 == 17 && !rounds[k].empty()) rounds[k][0].range_m = std::numeric_limits<double>::quiet_NaN();
    if (k % 37 == 19) rounds[k].push_back({kAnchors.size() + 2, 10.0, 0});
  }
  return rounds;
}

std::vector<std::span<const RangeMeasurement>> spans_of(const std::vector<std::vector<RangeMeasurement>>& rounds) {
  return {rounds.begin(), rounds.end()};
}

TEST(UwbBatch, EstimatePositionsGivesEachSetsBitsOnEveryInstructionSet) {
  constexpr std::size_t kCount = 203;  // no multiple of any vector width
  std::mt19937_64 rng(5);
  const std::vector<std::vector<RangeMeasurement>> rounds = random_rounds(rng, kCount);
  const std::vector<std::span<const RangeMeasurement>> spans = spans_of(rounds);
  const std::vector<int64_t> targets = hwy::SupportedAndGeneratedTargets();
  ASSERT_GE(targets.size(), 2U) << "one instruction set only: nothing to compare";
  // The defaults, and two iterations only (solves that stop unconverged).
  for (const int iterations : {UwbEstimatorOptions{}.max_iterations, 2}) {
    const UwbEstimatorOptions options{.max_iterations = iterations};
    // The reference: each set alone, on the first target.
    hwy::SetSupportedTargetsForTest(targets.front());
    std::vector<UwbFix> expected;
    for (const std::vector<RangeMeasurement>& round : rounds) {
      expected.push_back(estimate_position(kAnchors, round, kTagHeight, kSigma, options));
    }
    std::size_t statuses[4]{};
    std::size_t rejected = 0;
    for (const UwbFix& fix : expected) {
      ++statuses[static_cast<int>(fix.status)];
      rejected += fix.rejected;
    }
    // Every path of the fix is taken: each status (not_converged with two iterations) and, converged, the
    // outlier search.
    for (const UwbStatus status : {UwbStatus::ok, UwbStatus::too_few_ranges, UwbStatus::degenerate_geometry}) {
      EXPECT_GT(statuses[static_cast<int>(status)], 0U) << to_string(status);
    }
    if (iterations == 2) {
      EXPECT_GT(statuses[static_cast<int>(UwbStatus::not_converged)], 0U);
    } else {
      EXPECT_GT(rejected, 0U);
    }
    for (const int64_t target : targets) {
      hwy::SetSupportedTargetsForTest(target);
      std::vector<UwbFix> all(kCount), split(kCount);
      estimate_positions(kAnchors, spans, kTagHeight, kSigma, all, options);
      constexpr std::size_t kSplit = 45;
      estimate_positions(kAnchors, std::span(spans).first(kSplit), kTagHeight, kSigma, std::span(split).first(kSplit),
                         options);
      estimate_positions(kAnchors, std::span(spans).subspan(kSplit), kTagHeight, kSigma,
                         std::span(split).subspan(kSplit), options);
      for (std::size_t k = 0; k < kCount; ++k) {
        const std::string where = std::string(hwy::TargetName(target)) + ", " + std::to_string(iterations) +
                                  " iterations, set " + std::to_string(k);
        expect_same_fix(all[k], expected[k], where + " (all)");
        expect_same_fix(split[k], expected[k], where + " (split)");
        expect_same_fix(estimate_position(kAnchors, rounds[k], kTagHeight, kSigma, options), expected[k],
                        where + " (one)");
      }
    }
    hwy::SetSupportedTargetsForTest(0);
  }
}

// Localizers in fix mode with the shared installation, one with another installation and one in ranges mode:
// the array on_ranges leaves each as its own on_ranges does.
TEST(UwbBatch, LocalizersOverArraysEndAsTheirOwnOnRanges) {
  constexpr std::size_t kCount = 37;
  std::mt19937_64 rng(9);
  const std::vector<std::vector<RangeMeasurement>> rounds = random_rounds(rng, kCount);
  UwbParams uwb;
  uwb.anchors = kAnchors;
  UwbParams other = uwb;
  other.range_noise_std = 0.2;
  EkfParams fix_mode;
  EkfParams ranges_mode;
  ranges_mode.update = UwbUpdate::ranges;
  const auto make = [&](std::size_t k) {
    const Eigen::Vector3d start(10.0 + static_cast<double>(k), -5.0, 0.1 * static_cast<double>(k));
    if (k == 4) return Localizer(other, fix_mode, start);
    if (k == 9) return Localizer(uwb, ranges_mode, start);
    return Localizer(uwb, fix_mode, start);
  };
  std::vector<Localizer> one, many;
  for (std::size_t k = 0; k < kCount; ++k) {
    one.push_back(make(k));
    many.push_back(make(k));
  }
  std::vector<Localizer*> pointers;
  for (Localizer& l : many) pointers.push_back(&l);
  std::vector<UwbStatus> statuses(kCount);
  for (int round = 0; round < 3; ++round) {
    Localizer::on_ranges(pointers, rounds, statuses);
    for (std::size_t k = 0; k < kCount; ++k) {
      const std::string where = "round " + std::to_string(round) + ", localizer " + std::to_string(k);
      ASSERT_EQ(statuses[k], one[k].on_ranges(rounds[k])) << where;
      expect_same_fix(many[k].last_fix(), one[k].last_fix(), where);
      for (int r = 0; r < 3; ++r) {
        ASSERT_EQ(bits(many[k].pose()(r)), bits(one[k].pose()(r))) << where << ", pose " << r;
        for (int c = 0; c < 3; ++c) {
          ASSERT_EQ(bits(many[k].covariance()(r, c)), bits(one[k].covariance()(r, c))) << where << ", P " << r << c;
        }
      }
      ASSERT_EQ(many[k].reinitializations(), one[k].reinitializations()) << where;
    }
  }
}

TEST(UwbBatch, ArraysOfDifferentSizesAreRefused) {
  const std::vector<std::vector<RangeMeasurement>> rounds(2);
  const std::vector<std::span<const RangeMeasurement>> spans = spans_of(rounds);
  std::vector<UwbFix> fixes(1);
  test_support::expect_invalid_argument([&] { estimate_positions(kAnchors, spans, kTagHeight, kSigma, fixes); },
                                        "estimate_positions: arrays of one size (2 range sets, 1 fixes)");
  UwbParams uwb;
  Localizer localizer(uwb, EkfParams{}, {0.0, 0.0, 0.0});
  Localizer* const localizers[]{&localizer};
  std::vector<UwbStatus> statuses(1);
  test_support::expect_invalid_argument(
      [&] { Localizer::on_ranges(localizers, rounds, statuses); },
      "Localizer::on_ranges: arrays of one size (1 localizers, 2 range sets, 1 statuses)");
  test_support::expect_invalid_argument(
      [&] { Localizer::on_ranges(localizers, std::span(rounds).first(1), std::span<UwbStatus>()); },
      "Localizer::on_ranges: arrays of one size (1 localizers, 1 range sets, 0 statuses)");
}

}  // namespace
}  // namespace formation
