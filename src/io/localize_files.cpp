#include "formation/io/localize_files.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <system_error>

#include "formation/core/angles.hpp"
#include "formation/io/plan_output.hpp"

namespace formation::io {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(
        trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) return fields;
    start = comma + 1;
  }
}

// A CSV file read row by row, its columns found by name in the header.
class Table {
 public:
  Table(std::string_view text, std::string name) : text_(text), name_(std::move(name)) {
    if (!next_line()) {
      line_number_ = 1;
      fail_row("the file is empty: expected a header row");
    }
    header_ = split(line_);
  }

  // The column `column`'s index; refuses a file without it when `required`.
  std::optional<std::size_t> column(const std::string& column, bool required) {
    for (std::size_t i = 0; i < header_.size(); ++i) {
      if (header_[i] == column) return i;
    }
    if (!required) return std::nullopt;
    std::string names;
    for (const std::string_view h : header_) names += (names.empty() ? "" : ", ") + std::string(h);
    fail(column, "no such column in the header (" + names + ")");
  }

  // The next non-empty row; false at the end.
  bool next_row() {
    while (next_line()) {
      if (trim(line_).empty()) continue;
      fields_ = split(line_);
      if (fields_.size() < header_.size()) {
        fail_row("expected " + std::to_string(header_.size()) + " fields as in the header, found " +
                 std::to_string(fields_.size()));
      }
      return true;
    }
    return false;
  }

  double number(std::size_t index, const std::string& column) {
    const std::string_view field = fields_[index];
    double value = 0.0;
    const auto [end, error] = std::from_chars(field.data(), field.data() + field.size(), value);
    if (field.empty()) fail(column, "is empty: expected a number");
    if (error != std::errc() || end != field.data() + field.size()) {
      fail(column, "\"" + std::string(field) + "\" is not a number");
    }
    if (!std::isfinite(value)) fail(column, std::string(field) + " is not finite");
    return value;
  }

  std::size_t index(std::size_t field, const std::string& column, std::size_t count, const std::string& what) {
    const double value = number(field, column);
    if (value != std::floor(value) || value < 0.0 || value >= static_cast<double>(count)) {
      fail(column, format_value(value) + " is not " + what + " (" + std::to_string(count) + " of them: 0 to " +
                       std::to_string(count - 1) + ")");
    }
    return static_cast<std::size_t>(value);
  }

  // The time column: non-decreasing.
  double time(std::size_t field) {
    const double t = number(field, "t");
    if (t < last_time_) {
      fail("t",
           format_value(t) + " is before the previous row's " + format_value(last_time_) + ": times must not decrease");
    }
    last_time_ = t;
    return t;
  }

  [[noreturn]] void fail(const std::string& column, const std::string& what) const {
    throw LogFileError(name_ + ":" + std::to_string(line_number_) + ": " + column + ": " + what);
  }
  [[noreturn]] void fail_row(const std::string& what) const {
    throw LogFileError(name_ + ":" + std::to_string(line_number_) + ": " + what);
  }

 private:
  bool next_line() {
    if (position_ >= text_.size()) return false;
    const std::size_t end = text_.find('\n', position_);
    line_ = text_.substr(position_, end == std::string_view::npos ? std::string_view::npos : end - position_);
    position_ = end == std::string_view::npos ? text_.size() : end + 1;
    ++line_number_;
    return true;
  }

  std::string_view text_;
  std::string name_;
  std::size_t position_ = 0;
  int line_number_ = 0;
  std::string_view line_;
  std::vector<std::string_view> header_;
  std::vector<std::string_view> fields_;
  double last_time_ = -std::numeric_limits<double>::infinity();
};

nlohmann::json channel_json(const ChannelSummary& c) {
  double mean = 0.0;
  for (const double r : c.residuals) mean += r;
  const double n = static_cast<double>(c.residuals.size());
  if (n > 0) mean /= n;
  double variance = 0.0;
  for (const double r : c.residuals) variance += (r - mean) * (r - mean);
  if (n > 1) variance /= n - 1.0;
  return {{"tag", c.tag},
          {"anchor", c.anchor},
          {"count", c.count},
          {"rejected", c.rejected},
          {"downweighted", c.downweighted},
          {"bias", c.bias},
          {"bias_std", c.bias_std},
          {"residual_mean", mean},
          {"residual_std", std::sqrt(variance)}};
}

nlohmann::json summary_json(const Scenario& scenario, const LocalizeOutcome& o) {
  nlohmann::json j;
  j["update"] = to_string(scenario.ekf.update);
  if (!o.robot.empty()) j["robot"] = o.robot;
  j["ranges"] = o.ranges;
  j["odometry"] = o.with_odometry;
  j["estimates"] = o.replay.estimates.size();
  j["reinitializations"] = o.replay.reinitializations;
  j["first_measurement_time"] = o.replay.first_measurement_time;
  if (o.replay.first_estimate_time) {
    j["first_estimate_time"] = *o.replay.first_estimate_time;
    j["time_to_first_estimate"] = *o.replay.first_estimate_time - o.replay.first_measurement_time;
  }
  if (o.truth) {
    nlohmann::json t{{"compared", o.truth->compared},
                     {"position_rmse", o.truth->rmse},
                     {"position_median", o.truth->median},
                     {"position_p95", o.truth->p95},
                     {"position_max", o.truth->max}};
    if (o.truth->heading_rmse) t["heading_rmse_deg"] = rad_to_deg(*o.truth->heading_rmse);
    j["truth"] = t;
  }
  nlohmann::json channels = nlohmann::json::array();
  for (const ChannelSummary& c : o.replay.channels) channels.push_back(channel_json(c));
  j["channels"] = channels;
  return j;
}

std::string number(double v) {
  std::ostringstream s;
  s << std::setprecision(10) << v;
  return s.str();
}

}  // namespace

std::vector<TimedRange> parse_ranges_csv(std::string_view text, const std::string& name, std::size_t anchors,
                                         std::size_t tags) {
  Table table(text, name);
  const std::size_t t = *table.column("t", true);
  const std::size_t anchor = *table.column("anchor", true);
  const std::size_t range = *table.column("range", true);
  const std::optional<std::size_t> tag = table.column("tag", false);
  std::vector<TimedRange> rows;
  while (table.next_row()) {
    TimedRange r;
    r.t = table.time(t);
    r.anchor = table.index(anchor, "anchor", anchors, "an anchor index of uwb.anchors");
    r.range = table.number(range, "range");
    if (r.range < 0.0) table.fail("range", format_value(r.range) + " m is negative");
    if (tag) r.tag = table.index(*tag, "tag", tags, "a tag index of uwb.tags");
    rows.push_back(r);
  }
  if (rows.empty()) table.fail_row("no ranges after the header");
  return rows;
}

std::vector<OdometrySample> parse_odometry_csv(std::string_view text, const std::string& name) {
  Table table(text, name);
  const std::size_t t = *table.column("t", true);
  const std::size_t left = *table.column("v_left", true);
  const std::size_t right = *table.column("v_right", true);
  std::vector<OdometrySample> rows;
  while (table.next_row()) {
    OdometrySample o;
    o.t = table.time(t);
    o.v_left = table.number(left, "v_left");
    o.v_right = table.number(right, "v_right");
    rows.push_back(o);
  }
  return rows;
}

std::vector<TruthSample> parse_truth_csv(std::string_view text, const std::string& name) {
  Table table(text, name);
  const std::size_t t = *table.column("t", true);
  const std::size_t x = *table.column("x", true);
  const std::size_t y = *table.column("y", true);
  const std::optional<std::size_t> heading = table.column("heading", false);
  std::vector<TruthSample> rows;
  while (table.next_row()) {
    TruthSample s;
    s.t = table.time(t);
    s.x = table.number(x, "x");
    s.y = table.number(y, "y");
    s.heading = heading ? table.number(*heading, "heading") : std::numeric_limits<double>::quiet_NaN();
    rows.push_back(s);
  }
  return rows;
}

std::string read_log_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw LogFileError(path + ": cannot be read (" + std::strerror(errno) + ")");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw LogFileError(path + ": cannot be read");
  return text.str();
}

LocalizeOutcome localize_log(const Scenario& scenario, std::span<const TimedRange> ranges,
                             std::span<const OdometrySample> odometry,
                             const std::optional<std::vector<TruthSample>>& truth) {
  const Pose2& start = scenario.leader.start;
  return localize_log(scenario, Eigen::Vector3d(start.x, start.y, start.heading), ranges, odometry, truth);
}

LocalizeOutcome localize_log(const Scenario& scenario, const Eigen::Vector3d& start, std::span<const TimedRange> ranges,
                             std::span<const OdometrySample> odometry,
                             const std::optional<std::vector<TruthSample>>& truth) {
  LocalizeOutcome outcome;
  outcome.replay = replay_log(scenario.uwb, scenario.ekf, scenario.robot.wheel_base, start, ranges, odometry);
  outcome.with_odometry = !odometry.empty();
  outcome.ranges = ranges.size();
  if (truth) {
    outcome.truth = compare_with_truth(outcome.replay.estimates, *truth);
    outcome.truth_track = *truth;
  }
  return outcome;
}

std::string localize_summary_json(const Scenario& scenario, const LocalizeOutcome& outcome) {
  const nlohmann::json json = summary_json(scenario, outcome);
  require_finite_json(json, "summary.json");
  return json.dump(2) + "\n";
}

OutputFiles localize_files(const Scenario& scenario, const LocalizeOutcome& outcome,
                           const std::optional<std::string>& report_title) {
  std::ostringstream csv;
  csv << "t,x,y,heading,xx,xy,yy\n";
  for (const EstimateRow& e : outcome.replay.estimates) {
    const double values[]{e.t, e.x, e.y, e.heading, e.xx, e.xy, e.yy};
    for (std::size_t i = 0; i < std::size(values); ++i) {
      if (!std::isfinite(values[i]))
        throw OutputError("estimate.csv: a number at t = " + number(e.t) + " is not finite");
      csv << (i ? "," : "") << number(values[i]);
    }
    csv << "\n";
  }
  OutputFiles files{{"estimate.csv", csv.str()}, {"summary.json", localize_summary_json(scenario, outcome)}};
  if (report_title) files.emplace_back("report.html", localize_report_html(scenario, outcome, *report_title));
  return files;
}

}  // namespace formation::io
