#pragma once
// The plan's result files: plan.json (the path, the profile, each robot's limits and violations) and
// plan.csv (one row per robot per sample), and the pieces every result file shares: the error a file
// that cannot be written throws, CSV numbers and fields, the finiteness check of a JSON document.

#include <nlohmann/json.hpp>
#include <ostream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "formation/planning/plan.hpp"

namespace formation::io {

/// A result file that must not be written (a value that is not finite) or an output folder that
/// must not or cannot be written. The message names the file or the folder.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Every number is finite, and a key is present only where its value is defined: `closest_approach`
/// is left out for a single robot.
[[nodiscard]] nlohmann::json plan_to_json(const Plan& plan);

/// Which rows plan.csv and robots.csv hold (output.rate, output.robots): every `stride`-th sample and the
/// last, of the robots marked.
struct RowSelection {
  std::size_t stride{1};
  std::vector<bool> robots;  ///< by index in Plan::robots; empty: every robot

  [[nodiscard]] bool has_sample(std::size_t k, std::size_t samples) const noexcept {
    return k % stride == 0 || k + 1 == samples;
  }
  [[nodiscard]] bool has_robot(std::size_t robot) const noexcept { return robots.empty() || robots[robot]; }
};

/// Columns: t,robot,x,y,heading,v,omega,curvature,v_left,v_right,accel,v_paper,omega_paper,v_left_paper,v_right_paper;
/// the references evaluated as they are written. Throws OutputError ("plan.csv: x of left at t = 12.3 s is
/// nan") when a value is not finite; `out` then holds the rows before it.
void write_plan_csv(std::ostream& out, const Plan& plan, const RowSelection& rows = {});

/// Shortest text that reads back to the same double; deterministic across runs.
[[nodiscard]] std::string csv_number(double value);

/// A CSV field as RFC 4180 writes it: quoted, with its quotes doubled, when it holds a comma, a
/// quote, a CR or an LF; unchanged otherwise.
[[nodiscard]] std::string csv_field(std::string_view text);

/// Throws OutputError naming `file`, the key's path and, in an array of named objects, the object's
/// name ("summary.json: robots[left].uwb_rmse_m is nan") when a number in `document` is not finite.
void require_finite_json(const nlohmann::json& document, std::string_view file);

}  // namespace formation::io
