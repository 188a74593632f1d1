// The `formation` command: its command line (every subcommand and option) and the commands it runs.

#include "formation_app.hpp"

#include <sys/resource.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"
#include "formation/io/command_line.hpp"
#include "formation/io/localize_files.hpp"
#include "formation/io/recording_log.hpp"
#include "formation/io/run_files.hpp"
#include "formation/io/run_output.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"
#include "formation/report/report.hpp"
#include "formation/report/report_data.hpp"
#include "formation/report/run_session.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/simulator.hpp"
#ifdef FORMATION_HAVE_DDS
#include "formation/dds/cli.hpp"
#include "formation/dds/run_recording.hpp"
#endif

namespace {

using formation::Plan;
using formation::Scenario;

// A plan that breaks a limit is refused (no files) unless the user asks to see it anyway.
// A line on the terminal that long work keeps rewriting: what it does, how far, how fast, how much memory.
class ProgressLine {
 public:
  explicit ProgressLine(std::string what) : what_(std::move(what)), terminal_(isatty(STDERR_FILENO) != 0) {}
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;
  ~ProgressLine() {
    if (shown_) std::cerr << "\r" << std::string(width_, ' ') << "\r" << std::flush;
  }

  /// `done` in [0, 1], `detail` what to add (robots, simulated time), `items` robot-steps or -samples so far.
  void show(double done, const std::string& detail, double items) {
    if (!terminal_) return;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    std::ostringstream line;
    line.setf(std::ios::fixed);
    line.precision(0);
    line << "\r" << what_ << " " << done * 100.0 << "% · " << detail;
    line.precision(2);
    if (elapsed > 0.0) line << " · " << std::scientific << items / elapsed << std::fixed << " robot-steps/s";
    line.precision(0);
    line << " · " << static_cast<double>(usage.ru_maxrss) / 1024.0 << " MB";
    const std::string text = line.str();
    width_ = std::max(width_, text.size());
    std::cerr << text << std::string(width_ - text.size(), ' ') << std::flush;
    shown_ = true;
  }

 private:
  std::string what_;
  bool terminal_;
  bool shown_{false};
  std::size_t width_{0};
  std::chrono::steady_clock::time_point start_{std::chrono::steady_clock::now()};
};

// The signals a terminal or a supervisor sends (Ctrl-C, kill, a closed terminal) end plan and run
// between two steps of their work, through the stack, so that the output stage is removed and --out and
// --record are left as they were.
volatile std::sig_atomic_t g_signal = 0;

extern "C" void on_command_signal(int signal) { g_signal = signal; }

/// Thrown (not a std::exception, so that no refusal handler takes it) when a stop signal arrived.
struct Interrupted {
  int signal;
};

void stop_if_signalled() {
  if (g_signal != 0) throw Interrupted{g_signal};
}

void install_signal_handlers() {
  struct sigaction action {};
  action.sa_handler = on_command_signal;
  sigemptyset(&action.sa_mask);
  for (const int signal : {SIGINT, SIGTERM, SIGHUP}) sigaction(signal, &action, nullptr);
  // Past a file size limit (ulimit -f) a write then fails with EFBIG, which the writers report, instead
  // of the process dying with its stage left behind.
  std::signal(SIGXFSZ, SIG_IGN);
}

Plan checked_plan(const Scenario& scenario, bool allow_infeasible, double max_samples) {
  const std::size_t robots = formation::formation_followers(scenario.formation).size() + 1;
  Plan plan = [&] {
    ProgressLine line("planning");
    return formation::plan_scenario(
        scenario,
        [&](double done, double samples) {
          stop_if_signalled();
          line.show(done, std::to_string(robots) + " robots", samples);
        },
        max_samples);
  }();
  formation::io::print_plan_summary(plan, std::cout);
  require_drivable(plan, allow_infeasible);
  return plan;
}

std::string title(const char* command, const std::string& scenario_file) {
  return std::string("formation ") + command + " — " +
         (scenario_file.empty() ? std::string("default scenario")
                                : std::filesystem::path(scenario_file).filename().string());
}

struct Options {
  std::string scenario_file;
  std::filesystem::path out_dir{"formation-out"};
  bool allow_infeasible{false};
  bool no_report{false};
  double max_samples{formation::kDefaultMaxSamples};
  int threads{0};
  std::filesystem::path record;  ///< run: every topic as rosbag2 MCAP (docs/dds.md, "Recording")
};

// The options `plan` and `run` share, bound to one Options value.
void add_plan_and_run_options(CLI::App& command, Options& options, const std::string& allow_infeasible_help) {
  command.add_option("scenario", options.scenario_file, "Scenario YAML file (default: the built-in default scenario)");
  command
      .add_option("-o,--out", options.out_dir,
                  "Output directory: a new or empty folder, or an earlier output, which is replaced whole")
      ->capture_default_str();
  command.add_flag("--allow-infeasible", options.allow_infeasible, allow_infeasible_help);
  command.add_flag("--no-report", options.no_report, "Do not write DIR/report.html");
  command
      .add_option("--max-samples", options.max_samples,
                  "Refuse a plan or a run whose samples x robots exceed this (the work budget; raise it for long runs)")
      ->capture_default_str()
      ->check(formation::io::finite_number(1.0, 1e12));
  command
      .add_option("--threads", options.threads,
                  "Threads that step a run's robots (0: every core; at most the number of processors); the results do "
                  "not depend on it")
      ->capture_default_str()
      ->check(CLI::Range(0, 1024));
}

Scenario load_or_default(const Options& options) {
  return options.scenario_file.empty() ? Scenario{} : formation::io::load_scenario(options.scenario_file);
}

// What every command checks before it computes anything: that its output folder may be written.
void check_before_computing(const Options& options) {
  formation::io::check_output_dir(options.out_dir, options.scenario_file);
}

// Replaces the output folder with the stage and lists what it holds.
void commit(formation::io::OutputStage& stage) {
  stop_if_signalled();
  stage.commit();
  std::cout << "wrote " << formation::io::path_list(stage.files()) << "\n";
}

int plan_command(const Options& options) {
  check_before_computing(options);
  const Scenario scenario = load_or_default(options);
  formation::io::check_before_planning(scenario, options.max_samples, false);
  const Plan plan = checked_plan(scenario, options.allow_infeasible, options.max_samples);
  const formation::io::RowSelection rows = formation::io::row_selection(scenario, plan);
  // The whole set replaces the output folder at once, or the folder is left as it was.
  formation::io::OutputStage stage(options.out_dir);
  formation::io::write_plan_files(stage, plan, rows);
  if (!options.no_report) {
    static_cast<void>(stage.write({{"report.html", formation::report::render_report(formation::report::plan_report_data(
                                                       scenario, plan, title("plan", options.scenario_file)))}}));
  }
  commit(stage);
  return 0;
}

// The run, shown on the terminal as it goes: the simulated time, robot-steps per second, memory.
void simulate_showing_progress(const Scenario& scenario, const Plan& plan, formation::report::RunSession& session,
                               const Options& options) {
  ProgressLine line("simulating");
  const double duration = formation::run_duration(scenario, plan);
  const std::string robots = std::to_string(plan.robots.size()) + " robots · ";
  const double robot_steps = static_cast<double>(session.steps() * plan.robots.size());
  formation::simulate(
      scenario, plan, session,
      [&](double fraction) {
        stop_if_signalled();
        std::ostringstream detail;
        detail.setf(std::ios::fixed);
        detail.precision(1);
        detail << robots << fraction * duration << " of " << duration << " s";
        line.show(fraction, detail.str(), fraction * robot_steps);
      },
      options.threads, options.max_samples);
}

#ifdef FORMATION_HAVE_DDS
// Closes `--record`'s file and says what it holds.
void close_recording(formation::dds::RunRecording& recording, const std::filesystem::path& file) {
  recording.close();
  std::cout << "recorded " << recording.messages() << " messages into " << file.string();
  if (recording.failed() > 0) std::cout << " (" << recording.failed() << " could not be written)";
  std::cout << "\n";
}
#endif

int run_command(const Options& options) {
  check_before_computing(options);
#ifdef FORMATION_HAVE_DDS
  if (!options.record.empty()) formation::io::check_record_file(options.record, options.out_dir, options.scenario_file);
#endif
  const Scenario scenario = load_or_default(options);
  formation::io::check_before_planning(scenario, options.max_samples, true);
#ifdef FORMATION_HAVE_DDS
  if (!options.record.empty()) formation::dds::RunRecording::require_within_budget(scenario);
#endif
  const Plan plan = checked_plan(scenario, options.allow_infeasible, options.max_samples);
  // Time scaling lengthens the run: its budget and its pairs are checked again, before the files are made.
  formation::require_runnable(scenario, plan, options.max_samples);
  formation::io::OutputStage stage(options.out_dir);
  // The run is observed as it happens: metrics, the rows of robots.csv (to disk) and what the report draws.
  formation::report::RunSession session(scenario, plan, stage);
#ifdef FORMATION_HAVE_DDS
  // The topics `formation launch --record` writes, from this process's steps.
  // It is written under a temporary name and put in place with the output folder: all or nothing.
  std::optional<formation::io::StagedFile> record_file;
  std::optional<formation::dds::RunRecording> recording;
  if (!options.record.empty())
    session.observe(recording.emplace(record_file.emplace(options.record).path(), scenario, plan));
#endif
  simulate_showing_progress(scenario, plan, session, options);
  const formation::RunSummary& summary = session.finish();
#ifdef FORMATION_HAVE_DDS
  if (recording) close_recording(*recording, options.record);
#endif
  formation::io::print_run_summary(summary, std::cout);
  const std::optional<std::string> report_title =
      options.no_report ? std::nullopt : std::optional(title("run", options.scenario_file));
  static_cast<void>(stage.write(session.files(report_title)));
  commit(stage);
#ifdef FORMATION_HAVE_DDS
  if (record_file) record_file->commit();
#endif
  return 0;
}

struct LocalizeOptions {
  std::string ranges;
  std::string odometry;
  std::string truth;
  std::string recording;
  std::string robot;
};

// Replays recorded ranges (and odometry) through the robots' localization and compares with the truth.
int localize_command(const Options& options, const LocalizeOptions& logs) {
  check_before_computing(options);
  const Scenario scenario = load_or_default(options);
  std::optional<std::vector<formation::TruthSample>> truth;
  if (!logs.truth.empty()) {
    truth = formation::io::parse_truth_csv(formation::io::read_log_file(logs.truth), logs.truth);
  }
  formation::io::LocalizeOutcome outcome;
  if (!logs.recording.empty()) {
    outcome = formation::io::localize_recording(scenario, logs.recording, logs.robot, truth);
  } else {
    const std::size_t tags = scenario.uwb.body_tags().size();
    const std::vector<formation::TimedRange> ranges = formation::io::parse_ranges_csv(
        formation::io::read_log_file(logs.ranges), logs.ranges, scenario.uwb.anchors.size(), tags);
    const std::vector<formation::OdometrySample> odometry =
        logs.odometry.empty()
            ? std::vector<formation::OdometrySample>{}
            : formation::io::parse_odometry_csv(formation::io::read_log_file(logs.odometry), logs.odometry);
    stop_if_signalled();
    outcome = formation::io::localize_log(scenario, ranges, odometry, truth);
  }
  stop_if_signalled();
  std::cout << "localized " << outcome.ranges << " ranges" << (outcome.robot.empty() ? "" : " of " + outcome.robot)
            << (outcome.with_odometry ? " with odometry" : "") << ": " << outcome.replay.estimates.size()
            << " estimates, " << outcome.replay.reinitializations << " re-initialisations\n";
  if (outcome.truth && outcome.truth->compared > 0) {
    std::cout << "against the truth: position RMSE " << outcome.truth->rmse << " m, median " << outcome.truth->median
              << " m, p95 " << outcome.truth->p95 << " m, max " << outcome.truth->max << " m\n";
  }
  const std::optional<std::string> report_title =
      options.no_report ? std::nullopt : std::optional(title("localize", options.scenario_file));
  formation::io::OutputStage stage(options.out_dir);
  static_cast<void>(stage.write(formation::io::localize_files(scenario, outcome, report_title)));
  commit(stage);
  return 0;
}

// 0 when everything printed reached the standard output, else 1 with a message: `formation scenario >
// file` on a full disk must not exit 0 with an empty file.
int standard_output_written() {
  std::cout.flush();
  if (std::cout) return 0;
  std::cerr << "error: could not write the standard output (" << std::strerror(errno) << ")\n";
  return 1;
}

}  // namespace

namespace formation::app {

struct CommandLine::State {
  CLI::App app{
      "formation: leader-follower formation control of differential-drive robots with UWB localization.\n"
      "Plans the leader's cubic path and trapezoidal velocity profile (Tatli et al. 2021) and every\n"
      "follower's reference by homogeneous transformation. Every scenario key is optional; see\n"
      "`formation scenario` for all of them with their defaults and units."};
  Options options;
  CLI::App* plan{nullptr};
  CLI::App* run{nullptr};
  CLI::App* localize{nullptr};
  LocalizeOptions logs;
  bool markdown{false};
#ifdef FORMATION_HAVE_DDS
  std::unique_ptr<formation::dds::Commands> dds_commands;
#endif
};

CommandLine::CommandLine() : state_(std::make_unique<State>()) {
  CLI::App& app = state_->app;
  Options& options = state_->options;
  app.require_subcommand(1);

  auto* plan = app.add_subcommand("plan",
                                  "Plan the leader's path and profile and every robot's reference.\n"
                                  "Writes DIR/plan.json, DIR/plan.csv and DIR/report.html and prints a summary.");
  add_plan_and_run_options(*plan, options,
                           "Write the files of a plan that breaks a wheel limit or the minimum separation");

  auto* run =
      app.add_subcommand("run",
                         "Plan, then simulate the robots in closed loop: wheel motors under PID,\n"
                         "UWB localization fused with odometry, tracking, faults. Writes the plan's\n"
                         "files, DIR/robots.csv, DIR/summary.json and DIR/report.html, and prints the metrics.");
  add_plan_and_run_options(*run, options, "Simulate a plan that breaks a wheel limit or the minimum separation");
#ifdef FORMATION_HAVE_DDS
  run->add_option(
      "--record", options.record,
      "Also record every topic of `formation launch` as rosbag2 MCAP into FILE.mcap (ros2 bag play, Foxglove)");
#endif

  LocalizeOptions& logs = state_->logs;
  auto* localize = app.add_subcommand(
      "localize",
      "Replay recorded UWB ranges (and wheel odometry) through the robots' localization: the scenario's uwb,\n"
      "ekf and robot.wheel_base keys, the robot starting where leader.start says. Writes DIR/estimate.csv,\n"
      "DIR/summary.json and DIR/report.html, against the truth when given.");
  localize->add_option("scenario", options.scenario_file,
                       "Scenario YAML file (default: the built-in default scenario)");
  // The measurements: CSV logs or a recording, one of the two. Checked after parsing rather than by an
  // option group with require_option, on which CLI11 2.3 loops forever for some stray arguments.
  auto* ranges =
      localize->add_option("--ranges", logs.ranges, "RANGES.csv: t, anchor, range and optionally tag, one range a row");
  auto* recording = localize->add_option(
      "--recording", logs.recording,
      "RUN.mcap of `run --record` or `launch --record`: a robot's measured ranges and wheel speeds, the robot\n"
      "starting where the scenario's plan starts it");
  recording->excludes(ranges);
  localize->parse_complete_callback([ranges, recording] {
    if (ranges->count() == 0 && recording->count() == 0) throw CLI::RequiredError("--ranges or --recording");
  });
  localize->add_option("--odometry", logs.odometry, "ODOM.csv: t, v_left, v_right (wheel ground speeds, m/s)")
      ->excludes(recording);
  localize
      ->add_option("--robot", logs.robot, "With --recording: the robot whose measurements to replay (default: the first)")
      ->needs(recording);
  localize->add_option("--truth", logs.truth, "TRUTH.csv: t, x, y and optionally heading (rad)");
  localize
      ->add_option("-o,--out", options.out_dir,
                   "Output directory: a new or empty folder, or an earlier output, which is replaced whole")
      ->capture_default_str();
  localize->add_flag("--no-report", options.no_report, "Do not write DIR/report.html");

  auto* scenario =
      app.add_subcommand("scenario", "Print the default scenario as a commented YAML file to copy and edit.");
  scenario->add_flag("--markdown", state_->markdown,
                     "Print the table of scenario keys (key, default, unit, range, meaning) in Markdown");

#ifdef FORMATION_HAVE_DDS
  state_->dds_commands = formation::dds::add_commands(app);  // `node` and `launch` (docs/dds.md)
#endif
  state_->plan = plan;
  state_->run = run;
  state_->localize = localize;
}

CommandLine::~CommandLine() = default;

CLI::App& CommandLine::app() noexcept { return state_->app; }

std::optional<int> CommandLine::parse(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  try {
    state_->app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    // CLI11 prints the message (or the help, which exits 0); every refused command line exits 1, as
    // every other refusal does, not with CLI11's own codes (105, 109, ...).
    return state_->app.exit(error, out, err) == 0 ? 0 : 1;
  }
  return std::nullopt;
}

int CommandLine::run() {
  const Options& options = state_->options;
  install_signal_handlers();  // node and launch install their own for these signals
  try {
#ifdef FORMATION_HAVE_DDS
    if (state_->dds_commands->parsed()) return state_->dds_commands->run();
#endif
    if (state_->plan->parsed()) return plan_command(options) == 0 ? standard_output_written() : 1;
    if (state_->run->parsed()) return run_command(options) == 0 ? standard_output_written() : 1;
    if (state_->localize->parsed()) return localize_command(options, state_->logs) == 0 ? standard_output_written() : 1;
    if (state_->markdown) {
      std::cout << formation::io::scenario_keys_markdown();
    } else {
      std::cout << formation::io::default_scenario_yaml();
    }
    return standard_output_written();
  } catch (const formation::io::ScenarioError& error) {
    std::cerr << "error: " << error.what() << "\n";
  } catch (const formation::ParameterError& error) {
    // A refusal after loading (planning, the budget) is shown at its key's line, as the loader's are.
    if (options.scenario_file.empty()) {
      std::cerr << "error: default scenario: " << error.what() << "\n";
    } else {
      std::cerr << "error: " << formation::io::locate_error(error, options.scenario_file).what() << "\n";
    }
  } catch (const std::exception& error) {
    std::cerr << "error: " << error.what() << "\n";
  } catch (const Interrupted& interrupted) {
    std::cerr << "formation: stopped by SIG" << sigabbrev_np(interrupted.signal) << "; no files written\n";
    return 128 + interrupted.signal;
  }
  return 1;
}

int main(int argc, char** argv) {
  CommandLine command_line;
  if (const std::optional<int> refused = command_line.parse(argc, argv, std::cout, std::cerr)) return *refused;
  return command_line.run();
}

}  // namespace formation::app
