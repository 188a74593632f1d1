// The `formation` command: plan a formation's references, print the default scenario.

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>

#include "formation/io/plan_output.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/plan.hpp"
#include "formation/validation.hpp"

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
  for (const auto& robot : plan.robots) {
    out << "  " << robot.name << ": max speed " << robot.max_speed << " m/s, max wheel speed "
        << robot.max_wheel_speed << " m/s (limit " << plan.scenario.robot.max_wheel_speed << ")"
        << (robot.feasible() ? ", feasible\n" : ", INFEASIBLE\n");
    for (const auto& violation : robot.violations) out << "    " << violation.describe(robot.name) << "\n";
  }
}

int plan_command(const std::string& scenario_file, const std::filesystem::path& out_dir) {
  const Plan plan = formation::make_plan(load_or_default(scenario_file));
  // Everything is computed before the first file is written: a refused scenario leaves nothing behind.
  std::ostringstream csv;
  formation::io::write_plan_csv(csv, plan);
  const std::string json = formation::io::plan_to_json(plan).dump(2) + "\n";
  std::filesystem::create_directories(out_dir);
  formation::io::write_file_atomically(out_dir / "plan.json", json);
  formation::io::write_file_atomically(out_dir / "plan.csv", csv.str());
  print_plan_summary(plan, std::cout);
  std::cout << "wrote " << (out_dir / "plan.json").string() << ", " << (out_dir / "plan.csv").string() << "\n";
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

  std::string scenario_file;
  std::filesystem::path out_dir = "formation-out";
  auto* plan = app.add_subcommand("plan", "Plan the leader's path and profile and every robot's reference.\n"
                                          "Writes DIR/plan.json and DIR/plan.csv and prints a summary.");
  plan->add_option("scenario", scenario_file, "Scenario YAML file (default: the built-in default scenario)")
      ->check(CLI::ExistingFile);
  plan->add_option("-o,--out", out_dir, "Output directory")->capture_default_str();

  app.add_subcommand("scenario", "Print the default scenario as a commented YAML file to copy and edit.");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    return app.exit(error);
  }
  try {
    if (plan->parsed()) return plan_command(scenario_file, out_dir);
    std::cout << formation::io::default_scenario_yaml();
    return 0;
  } catch (const formation::io::ScenarioError& error) {
    std::cerr << "error: " << error.what() << "\n";
  } catch (const formation::ParameterError& error) {
    std::cerr << "error: " << (scenario_file.empty() ? std::string("default scenario") : scenario_file) << ": "
              << error.what() << "\n";
  } catch (const std::exception& error) {
    std::cerr << "error: " << error.what() << "\n";
  }
  return 1;
}
