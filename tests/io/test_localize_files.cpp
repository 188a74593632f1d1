// `formation localize`'s files: the log readers' refusals (file:line: column: what) and the committed
// excerpt of the CUHK-SZ planar UWB data set (tests/data/uwb-cuhk-planar/, MIT licence), localized as
// the example scenarios say.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "formation/io/localize_files.hpp"
#include "formation/io/scenario_file.hpp"

namespace formation::io {
namespace {

const std::filesystem::path kSource = std::filesystem::path(FORMATION_SOURCE_DIR);

void expect_log_error(const std::function<void()>& action, const std::string& message) {
  try {
    action();
    ADD_FAILURE() << "no LogFileError, expected: " << message;
  } catch (const LogFileError& error) {
    EXPECT_EQ(std::string(error.what()), message);
  }
}

TEST(LocalizeFiles, ReadsColumnsByNameInAnyOrder) {
  const std::vector<TimedRange> ranges =
      parse_ranges_csv("range, extra ,t,anchor,tag\n5.5,x,0.1,2,1\n\n6,y,0.1,0,0\r\n", "r.csv", 3, 2);
  ASSERT_EQ(ranges.size(), 2U);
  EXPECT_EQ(ranges[0].t, 0.1);
  EXPECT_EQ(ranges[0].anchor, 2U);
  EXPECT_EQ(ranges[0].tag, 1U);
  EXPECT_EQ(ranges[0].range, 5.5);
  EXPECT_EQ(ranges[1].range, 6.0);
  const std::vector<OdometrySample> odometry = parse_odometry_csv("t,v_right,v_left\n0,1,2\n", "o.csv");
  EXPECT_EQ(odometry[0].v_left, 2.0);
  EXPECT_EQ(odometry[0].v_right, 1.0);
  const std::vector<TruthSample> truth = parse_truth_csv("t,x,y\n0,1,2\n", "truth.csv");
  EXPECT_TRUE(std::isnan(truth[0].heading));
}

TEST(LocalizeFiles, RefusesABadFileAtItsLineAndColumn) {
  const auto ranges = [](const std::string& text) {
    return [text] { static_cast<void>(parse_ranges_csv(text, "r.csv", 8, 1)); };
  };
  expect_log_error(ranges(""), "r.csv:1: the file is empty: expected a header row");
  expect_log_error(ranges("t,anchor\n"), "r.csv:1: range: no such column in the header (t, anchor)");
  expect_log_error(ranges("t,anchor,range\n"), "r.csv:1: no ranges after the header");
  expect_log_error(ranges("t,anchor,range\n0,1\n"), "r.csv:2: expected 3 fields as in the header, found 2");
  expect_log_error(ranges("t,anchor,range\n0,1,abc\n"), "r.csv:2: range: \"abc\" is not a number");
  expect_log_error(ranges("t,anchor,range\n0,1,\n"), "r.csv:2: range: is empty: expected a number");
  expect_log_error(ranges("t,anchor,range\n0,1,inf\n"), "r.csv:2: range: inf is not finite");
  expect_log_error(ranges("t,anchor,range\n0,1,-0.5\n"), "r.csv:2: range: -0.5 m is negative");
  expect_log_error(ranges("t,anchor,range\n0,8,1\n"),
                   "r.csv:2: anchor: 8 is not an anchor index of uwb.anchors (8 of them: 0 to 7)");
  expect_log_error(ranges("t,anchor,range\n0,1.5,1\n"),
                   "r.csv:2: anchor: 1.5 is not an anchor index of uwb.anchors (8 of them: 0 to 7)");
  expect_log_error(ranges("t,anchor,range,tag\n0,1,1,1\n"),
                   "r.csv:2: tag: 1 is not a tag index of uwb.tags (1 of them: 0 to 0)");
  expect_log_error(ranges("t,anchor,range\n1,1,1\n0.5,1,1\n"),
                   "r.csv:3: t: 0.5 is before the previous row's 1: times must not decrease");
  expect_log_error([] { static_cast<void>(parse_odometry_csv("t,v_left\n", "o.csv")); },
                   "o.csv:1: v_right: no such column in the header (t, v_left)");
  expect_log_error([] { static_cast<void>(parse_truth_csv("t,x,y,heading\n0,1,2,nan\n", "truth.csv")); },
                   "truth.csv:2: heading: nan is not finite");
  expect_log_error([] { static_cast<void>(read_log_file("/nonexistent/ranges.csv")); },
                   "/nonexistent/ranges.csv: cannot be read (No such file or directory)");
}

std::vector<TimedRange> excerpt_ranges(const std::string& file, const Scenario& scenario) {
  return parse_ranges_csv(read_log_file((kSource / "tests/data/uwb-cuhk-planar" / file).string()), file,
                          scenario.uwb.anchors.size(), scenario.uwb.body_tags().size());
}

std::vector<TruthSample> excerpt_truth(const std::string& file) {
  return parse_truth_csv(read_log_file((kSource / "tests/data/uwb-cuhk-planar" / file).string()), file);
}

// Plain least squares on each time stamp's ranges: the baseline the filter must beat on real ranges.
double least_squares_rmse(const Scenario& scenario, const std::vector<TimedRange>& ranges,
                          const std::vector<TruthSample>& truth) {
  std::map<double, std::vector<RangeMeasurement>> rounds;
  for (const TimedRange& r : ranges) rounds[r.t].push_back({r.anchor, r.range, r.tag});
  std::vector<EstimateRow> fixes;
  for (const auto& [t, round] : rounds) {
    const UwbFix fix = uwb_fix(scenario.uwb, round);
    if (fix.status == UwbStatus::ok) fixes.push_back({t, fix.position.x(), fix.position.y(), 0, 0, 0, 0});
  }
  return compare_with_truth(fixes, truth).rmse;
}

// 30 s of the real set at 20 Hz: biased (+0.17 m) heavy-tailed ranges. The full run's figures are in
// README.md; on the excerpt the biases have less time to converge.
TEST(LocalizeRealData, TagT1BeatsLeastSquaresOnTheExcerpt) {
  const Scenario scenario = load_scenario(kSource / "examples/uwb-cuhk/t1.yaml");
  const std::vector<TimedRange> ranges = excerpt_ranges("ranges_t1.csv", scenario);
  const std::vector<TruthSample> truth = excerpt_truth("truth_t1.csv");
  const LocalizeOutcome outcome = localize_log(scenario, ranges, {}, truth);
  ASSERT_TRUE(outcome.truth.has_value());
  EXPECT_GT(outcome.truth->compared, 500U);
  EXPECT_LT(outcome.truth->rmse, 0.14);
  const double baseline = least_squares_rmse(scenario, ranges, truth);
  EXPECT_GT(baseline, 0.15);
  EXPECT_LT(outcome.truth->rmse, 0.8 * baseline);
  // Every bias estimated positive: two-way ranges run long.
  for (const ChannelSummary& c : outcome.replay.channels) EXPECT_GT(c.bias, 0.0) << "anchor " << c.anchor;
  ASSERT_TRUE(outcome.replay.first_estimate_time.has_value());
  EXPECT_EQ(*outcome.replay.first_estimate_time, outcome.replay.first_measurement_time);

  const nlohmann::json summary = nlohmann::json::parse(localize_summary_json(scenario, outcome));
  EXPECT_EQ(summary["update"], "ranges");
  EXPECT_EQ(summary["channels"].size(), 8U);
  EXPECT_DOUBLE_EQ(summary["truth"]["position_rmse"].get<double>(), outcome.truth->rmse);
}

TEST(LocalizeRealData, ThreeTagsDoBetterThanT1Alone) {
  const Scenario one = load_scenario(kSource / "examples/uwb-cuhk/t1.yaml");
  const Scenario three = load_scenario(kSource / "examples/uwb-cuhk/three_tags.yaml");
  const LocalizeOutcome t1 = localize_log(one, excerpt_ranges("ranges_t1.csv", one), {}, excerpt_truth("truth_t1.csv"));
  const LocalizeOutcome all =
      localize_log(three, excerpt_ranges("ranges.csv", three), {}, excerpt_truth("truth_body.csv"));
  ASSERT_TRUE(all.truth.has_value());
  EXPECT_LT(all.truth->rmse, t1.truth->rmse);
  EXPECT_EQ(all.replay.channels.size(), 24U);
  // The tags' lever arms make the heading observable without odometry.
  ASSERT_TRUE(all.truth->heading_rmse.has_value());
  EXPECT_LT(*all.truth->heading_rmse, 0.2);
}

TEST(LocalizeFiles, WritesTheEstimateTheSummaryAndTheReport) {
  const Scenario scenario = load_scenario(kSource / "examples/uwb-cuhk/t1.yaml");
  const std::vector<TimedRange> ranges = excerpt_ranges("ranges_t1.csv", scenario);
  const LocalizeOutcome outcome = localize_log(scenario, ranges, {}, std::nullopt);
  const OutputFiles files = localize_files(scenario, outcome, std::string("localize <t1>"));
  ASSERT_EQ(files.size(), 3U);
  EXPECT_EQ(files[0].first, "estimate.csv");
  EXPECT_EQ(files[0].second.substr(0, files[0].second.find('\n')), "t,x,y,heading,xx,xy,yy");
  EXPECT_EQ(std::count(files[0].second.begin(), files[0].second.end(), '\n'),
            static_cast<std::ptrdiff_t>(outcome.replay.estimates.size() + 1));
  EXPECT_EQ(nlohmann::json::parse(files[1].second).count("truth"), 0U);
  EXPECT_NE(files[2].second.find("<title>localize &lt;t1&gt;</title>"), std::string::npos);
  EXPECT_EQ(localize_files(scenario, outcome, std::nullopt).size(), 2U);
}

}  // namespace
}  // namespace formation::io
