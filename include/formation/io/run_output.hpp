#pragma once
// A run's result files: summary.json (the metrics) and robots.csv (one row per robot per sample).

#include <nlohmann/json.hpp>
#include <ostream>

#include "formation/sim/run_summary.hpp"

namespace formation::io {

[[nodiscard]] nlohmann::json summary_to_json(const RunSummary& summary);

[[nodiscard]] nlohmann::json step_metrics_to_json(const StepMetrics& metrics);

/// Columns: t,robot,x_ref,y_ref,heading_ref,v_ref,omega_ref,x,y,heading,v,omega,v_left,v_right,
/// x_est,y_est,heading_est,v_cmd,omega_cmd,status.
void write_robots_csv(std::ostream& out, const SimResult& result);

}  // namespace formation::io
