#pragma once
// A run's result files: summary.json (the metrics) and robots.csv (one row per robot per sample).

#include <nlohmann/json.hpp>
#include <ostream>

#include "formation/sim/run_summary.hpp"

namespace formation::io {

/// The metrics. A metric that is undefined is left out, never null: a fault's `recovery_time_s` when
/// it did not recover (`recovered` says so); see step_metrics_to_json for the step responses.
[[nodiscard]] nlohmann::json summary_to_json(const RunSummary& summary);

/// steady_state_error, final_value, overshoot_percent and the flags `rose` and `settled`;
/// `rise_time_s` only when the response rose, `settling_time_s` only when it settled. A step to its
/// own start value has no overshoot, rise or settling time: only the flags and the other two remain.
[[nodiscard]] nlohmann::json step_metrics_to_json(const StepMetrics& metrics);

/// Columns: t,robot,x_ref,y_ref,heading_ref,v_ref,omega_ref,x,y,heading,v,omega,v_left,v_right,
/// x_est,y_est,heading_est,v_cmd,omega_cmd,status. Throws OutputError ("robots.csv: x of left at
/// t = 12.3 s is nan") before writing anything when a value is not finite.
void write_robots_csv(std::ostream& out, const SimResult& result);

}  // namespace formation::io
