// The `formation` command: plan a formation's references, print the default scenario.

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>

#include <unistd.h>

#include "formation/io/plan_output.hpp"
#include "formation/io/run_output.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/plan.hpp"
#include "formation/report/report.hpp"
#include "formation/report/report_data.hpp"
#include "formation/run_summary.hpp"
#include "formation/simulator.hpp"
#include "formation/validation.hpp"
#ifdef FORMATION_HAVE_DDS
#include "formation/dds/cli.hpp"
#endif

namespace {

using formation::Plan;
using formation::Scenario;

Scenario load_or_default(const std::string& file) {
  if (file.empty()) return Scenario{};
  return formation::io::load_scenario(file);
}

void print_plan_summary(const Plan& plan, std::ostream& out) {
  const auto& profile = plan.profile();
  out.setf(std::ios::fixed);
  out.precision(2);
  out << "path: " << to_string(plan.path().kind()) << ", " << plan.leader.arc().length() << " m\n"
      << "profile: " << to_string(profile.kind()) << ", accelerate to " << profile.peak_speed() << " m/s by "
      << profile.accel_time() << " s, decelerate from " << profile.cruise_end() << " s, stop at "
      << profile.duration() << " s\n";
  if (plan.time_scaling.applied) {
    out << "time scaling: the leader slows where a robot would break a limit; " << plan.time_scaling.original_duration_s
        << " s -> " << profile.duration() << " s (+" << profile.duration() - plan.time_scaling.original_duration_s
        << " s)\n";
  }
  if (plan.robots.size() > 1) {
    out << "closest approach: " << plan.closest.a << " and " << plan.closest.b << ", " << plan.closest.distance_m
        << " m at t = " << plan.closest.time_s << " s (minimum " << plan.scenario.robot.min_separation << " m)\n";
  }
  for (const auto& robot : plan.robots) {
    out << "  " << robot.name << ": max speed " << robot.max_speed << " m/s, max wheel speed "
        << robot.max_wheel_speed << " m/s (limit " << plan.scenario.robot.max_wheel_speed << ")"
        << (robot.feasible() ? ", feasible\n" : ", INFEASIBLE\n");
    for (const auto& violation : robot.violations) out << "    " << violation.describe(robot.name) << "\n";
  }
}

// The files of a command, all computed before the first is written: a refused scenario or a failed
// computation leaves nothing behind.
using OutputFiles = std::vector<std::pair<std::string, std::string>>;

void write_outputs(const std::filesystem::path& out_dir, const OutputFiles& files) {
  std::filesystem::create_directories(out_dir);
  std::string names;
  for (const auto& [name, text] : files) {
    formation::io::write_file_atomically(out_dir / name, text);
    names += (names.empty() ? "" : ", ") + (out_dir / name).string();
  }
  std::cout << "wrote " << names << "\n";
}

OutputFiles plan_files(const Plan& plan) {
  std::ostringstream csv;
  formation::io::write_plan_csv(csv, plan);
  return {{"plan.json", formation::io::plan_to_json(plan).dump(2) + "\n"}, {"plan.csv", csv.str()}};
}

// A plan that breaks a limit is refused (no files) unless the user asks to see it anyway.
Plan checked_plan(const std::string& scenario_file, bool allow_infeasible) {
  Plan plan = formation::make_plan(load_or_default(scenario_file));
  print_plan_summary(plan, std::cout);
  require_drivable(plan, allow_infeasible);
  return plan;
}

std::string title(const char* command, const std::string& scenario_file) {
  return std::string("formation ") + command + " — " +
         (scenario_file.empty() ? std::string("default scenario") : std::filesystem::path(scenario_file).filename().string());
}

struct Options {
  std::string scenario_file;
  std::filesystem::path out_dir{"formation-out"};
  bool allow_infeasible{false};
  bool no_report{false};
};

// The options `plan` and `run` share, bound to one Options value.
void add_plan_and_run_options(CLI::App& command, Options& options, const std::string& allow_infeasible_help) {
  command.add_option("scenario", options.scenario_file, "Scenario YAML file (default: the built-in default scenario)")
      ->check(CLI::ExistingFile);
  command.add_option("-o,--out", options.out_dir, "Output directory")->capture_default_str();
  command.add_flag("--allow-infeasible", options.allow_infeasible, allow_infeasible_help);
  command.add_flag("--no-report", options.no_report, "Do not write DIR/report.html");
}

int plan_command(const Options& options) {
  const Plan plan = checked_plan(options.scenario_file, options.allow_infeasible);
  OutputFiles files = plan_files(plan);
  if (!options.no_report) {
    files.emplace_back("report.html", formation::report::render_report(
                                          formation::report::plan_report_data(plan, title("plan", options.scenario_file))));
  }
  write_outputs(options.out_dir, files);
  return 0;
}

void print_run_summary(const formation::RunSummary& summary, std::ostream& out) {
  out.setf(std::ios::fixed);
  out.precision(3);
  out << "run: " << summary.duration_s << " s simulated; formation distance error RMS "
      << summary.formation_rms_error_m << " m\n";
  for (const auto& robot : summary.robots) {
    out << "  " << robot.name << ": tracking RMSE " << robot.position_rmse_m << " m (max " << robot.position_max_m
        << "), UWB RMSE " << robot.uwb_rmse_m << " m, estimate RMSE " << robot.estimate_rmse_m << " m\n";
  }
  for (const auto& pair : summary.pairs) {
    out << "  distance " << pair.a << "-" << pair.b << " (" << pair.desired_m << " m): RMS error " << pair.rms_error_m
        << " m, max " << pair.max_error_m << " m\n";
  }
  const auto& steps = summary.steps;
  out << "  wheel steps, steady-state error with/without PID: linear " << steps.linear_pid.metrics.steady_state_error
      << " / " << steps.linear_feedforward.metrics.steady_state_error << " m/s, angular "
      << formation::rad_to_deg(steps.angular_pid.metrics.steady_state_error) << " / "
      << formation::rad_to_deg(steps.angular_feedforward.metrics.steady_state_error) << " deg/s\n";
  for (const auto& fault : summary.faults) {
    out << "  fault at " << fault.time_s << " s: " << fault.description << ": ";
    if (fault.recovery_time_s) {
      out << "recovered in " << *fault.recovery_time_s << " s\n";
    } else {
      out << "did not recover\n";
    }
  }
}

int run_command(const Options& options) {
  const Plan plan = checked_plan(options.scenario_file, options.allow_infeasible);
  const bool terminal = isatty(STDERR_FILENO) != 0;
  const formation::SimResult result = formation::simulate(plan, [terminal](double fraction) {
    if (terminal) std::cerr << "\rsimulating " << static_cast<int>(fraction * 100.0) << "%" << std::flush;
  });
  if (terminal) std::cerr << "\r" << std::string(20, ' ') << "\r";
  const formation::RunSummary summary = formation::summarize(plan, result);
  print_run_summary(summary, std::cout);
  OutputFiles files = plan_files(plan);
  std::ostringstream robots;
  formation::io::write_robots_csv(robots, result);
  files.emplace_back("robots.csv", robots.str());
  files.emplace_back("summary.json", formation::io::summary_to_json(summary).dump(2) + "\n");
  if (!options.no_report) {
    files.emplace_back("report.html", formation::report::render_report(formation::report::run_report_data(
                                          plan, result, summary, title("run", options.scenario_file))));
  }
  write_outputs(options.out_dir, files);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "formation: leader-follower formation control of differential-drive robots with UWB localization.\n"
      "Plans the leader's cubic path and trapezoidal velocity profile (Tatli et al. 2021) and every\n"
      "follower's reference by homogeneous transformation. Every scenario key is optional; see\n"
      "`formation scenario` for all of them with their defaults and units."};
  app.require_subcommand(1);

  Options options;
  auto* plan = app.add_subcommand("plan", "Plan the leader's path and profile and every robot's reference.\n"
                                          "Writes DIR/plan.json, DIR/plan.csv and DIR/report.html and prints a summary.");
  add_plan_and_run_options(*plan, options, "Write the files of a plan that breaks a wheel limit or the minimum separation");

  auto* run = app.add_subcommand("run", "Plan, then simulate the robots in closed loop: wheel motors under PID,\n"
                                        "UWB localization fused with odometry, tracking, faults. Writes the plan's\n"
                                        "files, DIR/robots.csv, DIR/summary.json and DIR/report.html, and prints the metrics.");
  add_plan_and_run_options(*run, options, "Simulate a plan that breaks a wheel limit or the minimum separation");

  auto* scenario = app.add_subcommand("scenario", "Print the default scenario as a commented YAML file to copy and edit.");
  bool markdown = false;
  scenario->add_flag("--markdown", markdown, "Print the table of scenario keys (key, default, unit, meaning) in Markdown");

#ifdef FORMATION_HAVE_DDS
  const auto dds_commands = formation::dds::add_commands(app);  // `node` and `launch` (docs/dds.md)
#endif

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    return app.exit(error);
  }
  try {
#ifdef FORMATION_HAVE_DDS
    if (dds_commands->parsed()) return dds_commands->run();
#endif
    if (plan->parsed()) return plan_command(options);
    if (run->parsed()) return run_command(options);
    if (markdown) {
      std::cout << "| key | default | unit | meaning |\n|---|---|---|---|\n";
      for (const auto& key : formation::io::scenario_keys()) {
        std::cout << "| `" << key.key << "` | `" << key.default_value << "` | " << key.unit << " | " << key.meaning << " |\n";
      }
    } else {
      std::cout << formation::io::default_scenario_yaml();
    }
    return 0;
  } catch (const formation::io::ScenarioError& error) {
    std::cerr << "error: " << error.what() << "\n";
  } catch (const formation::ParameterError& error) {
    std::cerr << "error: " << (options.scenario_file.empty() ? std::string("default scenario") : options.scenario_file) << ": "
              << error.what() << "\n";
  } catch (const std::exception& error) {
    std::cerr << "error: " << error.what() << "\n";
  }
  return 1;
}
