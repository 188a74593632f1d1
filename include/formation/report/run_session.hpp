#pragma once
// One run's outputs, set up in one place for `formation run`, Python's formation.simulate and the DDS
// world: the rows the scenario selects, the observers that make the outputs as the run happens
// (RunMetrics, robots.csv's RobotsCsvWriter, the report's DrawnRun, and any the caller adds, such as a
// recording), and the files they end in, in the order the commands list them. It lives in the report
// layer because one of those files is report.html.

#include <cstddef>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "formation/io/run_files.hpp"
#include "formation/io/run_output.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"
#include "formation/report/report_data.hpp"
#include "formation/sim/run_observer.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/scenario.hpp"

namespace formation::report {

/// Hand it to simulate (or replay a recorded run into it); it hands each call on to its observers.
class RunSession final : public RunObserver {
 public:
  /// Keeps robots.csv in memory, for files(). `file`: the scenario file the plan was made from and the
  /// run is run from, and its output keys. Throws ParameterError as io::row_selection. Both must outlive
  /// it. `lookahead_columns`: robots.csv holds the look-ahead points when the law pursues (the DDS world,
  /// whose robots do not send them, says false).
  RunSession(const io::ScenarioFile& file, const Plan& plan, bool lookahead_columns = true);
  /// Streams into `stage` from the start: plan.json and plan.csv now, robots.csv row by row as the run
  /// happens (`lookahead_columns` as above). Throws as io::row_selection and io::write_plan_files.
  RunSession(const io::ScenarioFile& file, const Plan& plan, io::OutputStage& stage, bool lookahead_columns = true);
  RunSession(io::ScenarioFile&&, const Plan&) = delete;
  RunSession(const io::ScenarioFile&, Plan&&) = delete;
  RunSession(const RunSession&) = delete;
  RunSession& operator=(const RunSession&) = delete;

  /// Another observer (a recording), called after the session's own; it must outlive the run.
  void observe(RunObserver& observer) { extra_.push_back(&observer); }

  void on_fix(std::size_t robot, const FixSample& fix) override;
  /// Handed to the observe()d observers only.
  void on_measurements(std::size_t robot, double t, const std::optional<WheelSpeeds>& odometry,
                       std::span<const RangeMeasurement> ranges) override;
  void on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) override;
  /// Its observers' parts, in the order above.
  std::size_t step_parts(std::size_t k, double t, const std::vector<RobotSample>& robots) override;
  void on_step_part(std::size_t part) override { parts_.run(part); }

  /// The run's steps (its TimeGrid's size).
  [[nodiscard]] std::size_t steps() const noexcept { return steps_; }
  [[nodiscard]] const io::RowSelection& rows() const noexcept { return rows_; }

  /// Ends the run: closes a streamed robots.csv and computes the summary, once. Throws io::OutputError
  /// naming robots.csv when it could not be written.
  const RunSummary& finish();
  /// The summary finish() computed.
  [[nodiscard]] const RunSummary& summary() const { return summary_.value(); }

  /// robots.csv as kept in memory (empty for a session streaming into a stage).
  [[nodiscard]] std::string robots_csv() const { return memory_csv_.str(); }

  /// The files after finish() that are not in a stage yet: in memory, plan.json, plan.csv and robots.csv
  /// first; then summary.json, `extra` (the DDS world's dds.json) and, with a `report_title`,
  /// report.html. Throws io::OutputError as io::run_files.
  [[nodiscard]] io::OutputFiles files(const std::optional<std::string>& report_title,
                                      const io::OutputFiles& extra = {}) const;

 private:
  const io::ScenarioFile& file_;
  const Plan& plan_;
  io::RowSelection rows_;
  std::size_t steps_;
  std::optional<io::StreamedFile> streamed_csv_;  ///< robots.csv in a stage
  std::ostringstream memory_csv_;                 ///< robots.csv otherwise
  RunMetrics metrics_;
  io::RobotsCsvWriter csv_;
  DrawnRun drawn_;
  std::vector<RunObserver*> extra_;
  StepParts parts_;
  std::optional<RunSummary> summary_;
};

}  // namespace formation::report
