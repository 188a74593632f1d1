#pragma once
// The result files of `formation plan`, `formation run` and the DDS world, and the summaries they print:
// one writer for every command, so that their files and their text cannot drift apart.

#include <filesystem>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "formation/planning/plan.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/simulator.hpp"

namespace formation::io {

/// A command's files, name and text, all computed before the first is written: a refused scenario or a
/// failed computation leaves nothing behind.
using OutputFiles = std::vector<std::pair<std::string, std::string>>;

/// plan.json and plan.csv.
[[nodiscard]] OutputFiles plan_files(const Plan& plan);

/// The plan's files, robots.csv and summary.json.
[[nodiscard]] OutputFiles run_files(const Plan& plan, const SimResult& result, const RunSummary& summary);

/// Writes every file into `out_dir` (created if missing), each through a temporary and a rename.
/// Returns the paths written, comma-separated. Throws std::runtime_error naming a file that fails.
std::string write_output_files(const std::filesystem::path& out_dir, const OutputFiles& files);

/// The path, the profile, time scaling, the closest approach and each robot's limits and violations.
void print_plan_summary(const Plan& plan, std::ostream& out);

/// The formation error, each robot's and pair's errors, the wheel steps and the faults' recoveries.
void print_run_summary(const RunSummary& summary, std::ostream& out);

}  // namespace formation::io
