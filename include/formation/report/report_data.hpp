#pragma once
// The report's data object (see report/report.js for its layout) from a plan and, for a run, its
// simulation and summary. Long series are decimated for display; the CSV files keep every sample.

#include <nlohmann/json.hpp>

#include "formation/planning/plan.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/simulator.hpp"

namespace formation::report {

/// At most this many points per series in the page, so that a long run stays quick to open.
inline constexpr std::size_t kMaxPointsPerSeries = 2000;

[[nodiscard]] nlohmann::json plan_report_data(const Scenario& scenario, const Plan& plan, const std::string& title);

[[nodiscard]] nlohmann::json run_report_data(const Scenario& scenario, const Plan& plan, const SimResult& result, const RunSummary& summary,
                                             const std::string& title);

}  // namespace formation::report
