#pragma once
// The files of `formation localize`: the recorded ranges, odometry and truth it reads (CSV with a header
// row, columns found by name, other columns ignored), and estimate.csv, summary.json and report.html it
// writes. A file that cannot be read is refused whole with `file:line: column: what is wrong`.

#include <cstddef>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "formation/io/run_files.hpp"
#include "formation/localization/replay.hpp"
#include "formation/sim/scenario.hpp"

namespace formation::io {

/// A log file refused: what() is `file:line: column: what is wrong` (`file:line: what` for a whole row).
class LogFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// RANGES.csv: `t` [s] (non-decreasing), `anchor` (index into uwb.anchors), `range` [m], optional `tag`
/// (index into the tags, default 0). `name` is how errors call the file. Throws LogFileError.
[[nodiscard]] std::vector<TimedRange> parse_ranges_csv(std::string_view text, const std::string& name,
                                                       std::size_t anchors, std::size_t tags);
/// ODOM.csv: `t` [s] (non-decreasing), `v_left`, `v_right` [m/s]. Throws LogFileError.
[[nodiscard]] std::vector<OdometrySample> parse_odometry_csv(std::string_view text, const std::string& name);
/// TRUTH.csv: `t` [s] (non-decreasing), `x`, `y` [m], optional `heading` [rad]. Throws LogFileError.
[[nodiscard]] std::vector<TruthSample> parse_truth_csv(std::string_view text, const std::string& name);

/// The whole file's text; throws LogFileError("FILE: cannot be read (reason)").
[[nodiscard]] std::string read_log_file(const std::string& path);

/// What `formation localize` computed, ready to be written.
struct LocalizeOutcome {
  ReplayResult replay;
  std::optional<TruthComparison> truth;  ///< with a truth file
  std::vector<TruthSample> truth_track;  ///< the truth file's rows, for the report's map
  bool with_odometry = false;
  std::size_t ranges = 0;
  std::string robot;  ///< the robot of a recording (localize_recording), empty for CSV logs
};

/// Replays the log through the scenario's localization (uwb, ekf, robot.wheel_base), the robot believing it
/// starts at leader.start, and compares with `truth` when given. Never throws for a parsed log.
[[nodiscard]] LocalizeOutcome localize_log(const Scenario& scenario, std::span<const TimedRange> ranges,
                                           std::span<const OdometrySample> odometry,
                                           const std::optional<std::vector<TruthSample>>& truth);
/// The same with the robot believing it starts at `start` (x [m], y [m], heading [rad]).
[[nodiscard]] LocalizeOutcome localize_log(const Scenario& scenario, const Eigen::Vector3d& start,
                                           std::span<const TimedRange> ranges,
                                           std::span<const OdometrySample> odometry,
                                           const std::optional<std::vector<TruthSample>>& truth);

/// estimate.csv, summary.json and (unless `report_title` is empty) report.html. Throws OutputError
/// for a number that is not finite.
[[nodiscard]] OutputFiles localize_files(const Scenario& scenario, const LocalizeOutcome& outcome,
                                         const std::optional<std::string>& report_title);

/// report.html: the estimate and the truth on the map with the anchors, the error over time and the
/// residual histogram of each tag and anchor, as inline SVG (no script).
[[nodiscard]] std::string localize_report_html(const Scenario& scenario, const LocalizeOutcome& outcome,
                                               const std::string& title);

/// summary.json's text alone (what formation.localize returns as a dict).
[[nodiscard]] std::string localize_summary_json(const Scenario& scenario, const LocalizeOutcome& outcome);

}  // namespace formation::io
