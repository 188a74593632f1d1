#pragma once
// The plan's result files: plan.json (the path, the profile, each robot's limits and violations) and
// plan.csv (one row per robot per sample).

#include <filesystem>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

#include "formation/planning/plan.hpp"

namespace formation::io {

[[nodiscard]] nlohmann::json plan_to_json(const Plan& plan);

/// Columns: t,robot,x,y,heading,v,omega,curvature,v_left,v_right,accel,v_paper,omega_paper,v_left_paper,v_right_paper.
void write_plan_csv(std::ostream& out, const Plan& plan);

/// Shortest text that reads back to the same double; deterministic across runs.
[[nodiscard]] std::string csv_number(double value);

/// Writes `text` to `file` through a temporary file and a rename, so a failed write leaves nothing
/// half-written. Throws std::runtime_error naming the file.
void write_file_atomically(const std::filesystem::path& file, const std::string& text);

}  // namespace formation::io
