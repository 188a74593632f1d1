#pragma once
// A run's result files: summary.json (the metrics) and robots.csv (one row per robot per sample).

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "formation/io/plan_output.hpp"
#include "formation/sim/run_observer.hpp"
#include "formation/sim/run_summary.hpp"

namespace formation::io {

/// The metrics. A metric that is undefined is left out, never null: a fault's `recovery_time_s` when
/// it did not recover (`recovered` says so); see step_metrics_to_json for the step responses.
[[nodiscard]] nlohmann::json summary_to_json(const RunSummary& summary);

/// steady_state_error, final_value, overshoot_percent and the flags `rose` and `settled`;
/// `rise_time_s` only when the response rose, `settling_time_s` only when it settled. A step to its
/// own start value has no overshoot, rise or settling time: only the flags and the other two remain.
[[nodiscard]] nlohmann::json step_metrics_to_json(const StepMetrics& metrics);

/// robots.csv written as the run happens, the rows `rows` selects. Columns: t,robot,x_ref,y_ref,
/// heading_ref,v_ref,omega_ref,x,y,heading,v,omega,v_left,v_right,x_est,y_est,heading_est,v_cmd,
/// omega_cmd,status, and with `lookahead_columns` (a pursuit law's run) x_look,y_look. on_step throws
/// OutputError ("robots.csv: x of left at t = 12.3 s is nan") when a value is not finite, the rows before
/// it written.
class RobotsCsvWriter final : public RunObserver {
 public:
  /// `steps`: how many steps the run has (its last is always written).
  RobotsCsvWriter(std::ostream& out, std::vector<std::string> names, std::size_t steps, RowSelection rows = {},
                  bool lookahead_columns = false);
  void on_fix(std::size_t, const FixSample&) override {}
  void on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) override;

 private:
  std::ostream& out_;
  std::vector<std::string> names_;
  std::size_t steps_;
  RowSelection rows_;
  bool lookahead_columns_;
};

/// Whether a run of `scenario` has a look-ahead point to write: a pursuit law in closed loop.
[[nodiscard]] bool pursues(const Scenario& scenario);

/// Every row of a recorded run, as RobotsCsvWriter writes them.
void write_robots_csv(std::ostream& out, const SimResult& result, const RowSelection& rows = {},
                      bool lookahead_columns = false);

}  // namespace formation::io
