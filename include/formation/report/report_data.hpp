#pragma once
// The report's data object (see report/report.js for its layout) from a plan and, for a run, its
// simulation and summary. Long series are decimated for display; the CSV files keep every sample.

#include <nlohmann/json.hpp>

#include "formation/planning/plan.hpp"
#include "formation/sim/run_observer.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/simulator.hpp"

namespace formation::report {

/// At most this many points per series in the page, so that a long run stays quick to open.
inline constexpr std::size_t kMaxPointsPerSeries = 2000;
/// The report draws the series of the first this many robots (plan order) and the pairs among them; the
/// summary and the CSV files keep every robot.
inline constexpr std::size_t kMaxDrawnRobots = 50;

[[nodiscard]] nlohmann::json plan_report_data(const Scenario& scenario, const Plan& plan, const std::string& title);

/// What the run report draws, kept as the run happens: the drawn robots' steps at the drawn times only (at
/// most kMaxPointsPerSeries of them, evenly spaced, and the last; at most kMaxDrawnRobots robots), so that
/// neither a long run nor a large formation costs it more memory.
class DrawnRun final : public RunObserver {
 public:
  /// `steps`: how many steps the run has.
  DrawnRun(const Plan& plan, std::size_t steps);
  void on_fix(std::size_t, const FixSample&) override {}
  void on_step(std::size_t k, double t, const std::vector<RobotStep>& robots) override;
  /// The drawn steps (fixes, commands and statuses are not kept).
  [[nodiscard]] const SimResult& result() const noexcept { return result_; }
  /// The step number of each drawn step.
  [[nodiscard]] const std::vector<std::size_t>& indices() const noexcept { return indices_; }

 private:
  std::vector<std::size_t> indices_;
  std::size_t next_{0};
  SimResult result_;
};

[[nodiscard]] nlohmann::json run_report_data(const Scenario& scenario, const Plan& plan, const DrawnRun& drawn,
                                             const RunSummary& summary, const std::string& title);

}  // namespace formation::report
