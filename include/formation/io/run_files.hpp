#pragma once
// The result files of `formation plan`, `formation run` and the DDS world, the output folder they go
// into, and the summaries they print: one writer for every command, so that their files and their text
// cannot drift apart.
//
// An output folder always holds one complete set of files or is left as it was: the files are written
// into a new folder next to it, which then replaces it whole (OutputStage).

#include <filesystem>
#include <fstream>
#include <memory>
#include <ostream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "formation/io/output_params.hpp"
#include "formation/io/plan_output.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/simulator.hpp"

namespace formation::io {

/// A command's files, name and text, all computed before the first is written: a refused scenario or a
/// failed computation leaves nothing behind.
using OutputFiles = std::vector<std::pair<std::string, std::string>>;

/// The most rows plan.csv or robots.csv may hold: about 3 GB of text.
inline constexpr double kMaxCsvRows = 2e7;

/// Every how many samples of step `dt` (sim.dt) a row of plan.csv and robots.csv is written (output.rate;
/// 1 for every one).
[[nodiscard]] std::size_t output_stride(const OutputParams& output, double dt);

/// Which of the plan's robots output.robots names, by index in Plan::robots; empty for all of them.
/// Throws ParameterError ("output.robots[2]: zed is not a robot of the formation").
[[nodiscard]] std::vector<bool> output_robots(const OutputParams& output, const Plan& plan);

/// The rows `output` selects of `plan`, planned and run from `scenario` (output.rate, output.robots).
/// Throws ParameterError for a name that is not a robot of the plan, and at output.rate when plan.csv
/// (every sample of the plan) or robots.csv (every step of the run) would hold more than kMaxCsvRows rows.
[[nodiscard]] RowSelection row_selection(const OutputParams& output, const Scenario& scenario, const Plan& plan);

/// What is refused from the file alone, before planning: whatever its validate() refuses, plan.csv's and
/// robots.csv's rows as row_selection counts them, and, for a `run`, its robot-steps over `max_samples`
/// (require_runnable), with the plan's duration before time scaling (which only lengthens it;
/// row_selection and require_runnable check the planned one). Throws ParameterError naming the key.
void check_before_planning(const ScenarioFile& file, double max_samples, bool run);

/// plan.json and plan.csv (the rows `rows` selects). Throws OutputError naming the file, the column or
/// key, the robot and the time when a number is not finite.
[[nodiscard]] OutputFiles plan_files(const Plan& plan, const RowSelection& rows = {});

/// summary.json: the summary's JSON text. Throws OutputError as require_finite_json.
[[nodiscard]] OutputFiles::value_type summary_file(const RunSummary& summary);

/// The plan's files, robots.csv (as a RobotsCsvWriter wrote it) and summary.json; throws as plan_files.
[[nodiscard]] OutputFiles run_files(const Plan& plan, std::string robots_csv, const RunSummary& summary,
                                    const RowSelection& rows = {});

/// The file that marks a folder as a formation output, which a later command may replace whole.
inline constexpr std::string_view kOutputMarker = ".formation-output";

/// Refuses an output folder, before any computing, that must not be replaced or cannot be written:
/// the root folder, a home folder or a folder that holds one, the working folder or one of its
/// ancestors, the folder of `scenario_file` (when given) or one of its ancestors, an existing path that
/// is not a folder, a non-empty folder without the kOutputMarker, and a folder whose nearest existing
/// ancestor is not a writable folder. Throws OutputError naming the path.
void check_output_dir(const std::filesystem::path& out_dir, const std::filesystem::path& scenario_file = {});

/// A new output folder, `.NAME.tmp-<pid>` next to the folder NAME it will replace (missing parents are
/// created). It holds the kOutputMarker from the start. commit() puts it in the place of NAME (an
/// existing NAME is swapped out and removed); until then NAME is untouched, and a stage that is not
/// committed is removed with the parents it created.
class OutputStage {
 public:
  /// Throws OutputError naming `out_dir` when the folder cannot be created.
  explicit OutputStage(std::filesystem::path out_dir);
  /// The tag of the constructor that joins a stage another process owns.
  struct Joined {};
  /// Writes into `stage_dir`, a stage that another process owns and commits (is_output_stage), shown as
  /// `stage_dir`: commit() and the destructor leave it to its owner.
  OutputStage(std::filesystem::path stage_dir, Joined);
  OutputStage(const OutputStage&) = delete;
  OutputStage& operator=(const OutputStage&) = delete;
  ~OutputStage();

  /// The temporary folder being filled.
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }
  /// The output folder as the user named it: where its files are shown.
  [[nodiscard]] const std::filesystem::path& shown_dir() const noexcept { return out_dir_; }

  /// Writes each file into path(). Returns every file the stage holds, written or streamed
  /// (StreamedFile), in the order they were added, as their paths will be after commit(). Throws
  /// OutputError naming a file that fails.
  const std::vector<std::string>& write(const OutputFiles& files);

  /// Every file the stage holds so far, as write() returns them.
  [[nodiscard]] const std::vector<std::string>& files() const noexcept { return files_; }

  /// Replaces the output folder with the stage. Throws OutputError, leaving the output folder as it
  /// was, when the rename fails.
  void commit();

 private:
  std::filesystem::path out_dir_;  ///< as the user named it
  std::filesystem::path target_;   ///< out_dir_ resolved
  std::filesystem::path path_;
  std::vector<std::filesystem::path> created_parents_;  ///< outermost first
  std::vector<std::string> files_;                      ///< as shown after commit(), in the order added
  bool committed_{false};
  bool owned_{true};  ///< false for a joined stage: its owner commits or removes it

  friend class StreamedFile;
};

/// A result file written while it is computed (a CSV row by row) into an OutputStage, through the stream's
/// bounded buffer: its size costs no memory.
class StreamedFile {
 public:
  /// Throws OutputError naming the file when it cannot be created. The stage lists it from now on.
  StreamedFile(OutputStage& stage, const std::string& name, const std::filesystem::path& shown_dir);
  [[nodiscard]] std::ostream& stream() noexcept { return out_; }
  /// Flushes the file to disk and closes it. Throws OutputError naming it when a write failed.
  void close();

 private:
  std::filesystem::path path_;
  std::string shown_;
  std::ofstream out_;
};

/// True when `dir` is a stage that another process owns and commits (`formation launch` hands its stage
/// to the world process as its --out): write_output_files writes into it without replacing it.
[[nodiscard]] bool is_output_stage(const std::filesystem::path& dir);

/// The stage a command's files go into: a new one that replaces `out_dir` when committed (after
/// check_output_dir), or, when `out_dir` is a stage that another process owns (is_output_stage:
/// `formation launch` hands its stage to the world process as its --out), that stage joined. Throws
/// OutputError naming `out_dir`.
[[nodiscard]] std::unique_ptr<OutputStage> open_output_stage(const std::filesystem::path& out_dir);

/// Replaces `out_dir` whole with a folder holding exactly `files` (and the marker), through an
/// OutputStage; into a stage (is_output_stage) it only adds the files. Checks `out_dir` first
/// (check_output_dir). Returns the paths written, in order. Throws OutputError naming a path that
/// fails; `out_dir` is then left as it was.
std::vector<std::string> write_output_files(const std::filesystem::path& out_dir, const OutputFiles& files);

/// Refuses, before any computing, a `--record` file that must not be written: one that is not a regular
/// file or a new path (a folder, a FIFO, which would block, a device), the scenario file, a path inside
/// `out_dir` (which the output swap would delete) or `out_dir` itself, and one whose folder is missing or
/// not writable. Throws OutputError("--record PATH: …").
void check_record_file(const std::filesystem::path& record, const std::filesystem::path& out_dir,
                       const std::filesystem::path& scenario_file);

/// A file written under a temporary name, `.NAME.tmp-<pid>` beside NAME, and renamed to NAME by
/// commit(): NAME is a complete file or left as it was. Not committed, the temporary file is removed.
class StagedFile {
 public:
  explicit StagedFile(std::filesystem::path file);
  StagedFile(const StagedFile&) = delete;
  StagedFile& operator=(const StagedFile&) = delete;
  ~StagedFile();

  /// Where to write.
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }
  /// Renames path() to the file. Throws OutputError naming it when the rename fails.
  void commit();

 private:
  std::filesystem::path file_;
  std::filesystem::path path_;
  bool committed_{false};
};

/// `paths` as the commands print them: comma-separated.
[[nodiscard]] std::string path_list(const std::vector<std::string>& paths);

/// A plan's files into `stage`: plan.json, then plan.csv streamed as it is evaluated (the rows `rows`
/// selects). Throws as plan_files.
void write_plan_files(OutputStage& stage, const Plan& plan, const RowSelection& rows);

/// The path, the profile, time scaling, the closest approach and each robot's limits and violations.
void print_plan_summary(const Plan& plan, std::ostream& out);

/// The formation error, each robot's and pair's errors, the wheel steps and the faults' recoveries.
void print_run_summary(const RunSummary& summary, std::ostream& out);

}  // namespace formation::io
