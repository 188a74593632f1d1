#include "formation/io/run_output.hpp"

#include <cmath>

#include "formation/io/plan_output.hpp"

namespace formation::io {

namespace {
// NaN and infinity are not JSON: an undefined metric is null.
nlohmann::json number(double value) { return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr); }
}  // namespace

nlohmann::json step_metrics_to_json(const StepMetrics& metrics) {
  return {{"rise_time_s", number(metrics.rise_time_s)},
          {"overshoot_percent", number(metrics.overshoot_percent)},
          {"settling_time_s", number(metrics.settling_time_s)},
          {"steady_state_error", number(metrics.steady_state_error)},
          {"final_value", number(metrics.final_value)},
          {"rose", metrics.rose},
          {"settled", metrics.settled}};
}

nlohmann::json summary_to_json(const RunSummary& summary) {
  nlohmann::json robots = nlohmann::json::array();
  for (const RobotMetrics& r : summary.robots) {
    robots.push_back({{"name", r.name},
                      {"position_rmse_m", r.position_rmse_m},
                      {"position_max_m", r.position_max_m},
                      {"heading_rmse_rad", r.heading_rmse_rad},
                      {"uwb_rmse_m", r.uwb_rmse_m},
                      {"uwb_max_m", r.uwb_max_m},
                      {"estimate_rmse_m", r.estimate_rmse_m},
                      {"estimate_max_m", r.estimate_max_m},
                      {"v_rmse_mps", r.v_rmse_mps},
                      {"omega_rmse_radps", r.omega_rmse_radps},
                      {"uwb_fixes", r.fixes},
                      {"uwb_failed_fixes", r.failed_fixes}});
  }
  nlohmann::json pairs = nlohmann::json::array();
  for (const PairMetrics& p : summary.pairs) {
    pairs.push_back({{"a", p.a}, {"b", p.b}, {"desired_m", p.desired_m}, {"rms_error_m", p.rms_error_m},
                     {"max_error_m", p.max_error_m}});
  }
  nlohmann::json faults = nlohmann::json::array();
  for (const FaultRecovery& f : summary.faults) {
    faults.push_back({{"kind", f.kind},
                      {"description", f.description},
                      {"time_s", f.time_s},
                      {"peak_error_m", f.peak_error_m},
                      {"recovered", f.recovery_time_s.has_value()},
                      {"recovery_time_s", f.recovery_time_s ? nlohmann::json(*f.recovery_time_s) : nlohmann::json(nullptr)}});
  }
  const auto step = [](const StepResponse& pid, const StepResponse& feedforward, const char* unit) {
    return nlohmann::json{{"unit", unit},
                          {"target", pid.target},
                          {"with_pid", step_metrics_to_json(pid.metrics)},
                          {"without_pid", step_metrics_to_json(feedforward.metrics)}};
  };
  return {{"duration_s", summary.duration_s},
          {"formation_rms_error_m", summary.formation_rms_error_m},
          {"robots", robots},
          {"pairs", pairs},
          {"faults", faults},
          {"step_responses",
           {{"linear", step(summary.steps.linear_pid, summary.steps.linear_feedforward, "m/s")},
            {"angular", step(summary.steps.angular_pid, summary.steps.angular_feedforward, "rad/s")}}}};
}

void write_robots_csv(std::ostream& out, const SimResult& result) {
  out << "t,robot,x_ref,y_ref,heading_ref,v_ref,omega_ref,x,y,heading,v,omega,v_left,v_right,x_est,y_est,"
         "heading_est,v_cmd,omega_cmd,status\n";
  for (std::size_t k = 0; k < result.times.size(); ++k) {
    for (const RobotTrace& trace : result.robots) {
      const ReferenceState& ref = trace.reference[k];
      const Pose2& truth = trace.truth[k];
      const Pose2& estimate = trace.estimate[k];
      out << csv_number(result.times[k]) << ',' << trace.name;
      for (const double value : {ref.x, ref.y, ref.heading, ref.v, ref.omega, truth.x, truth.y, truth.heading,
                                 trace.v[k], trace.omega[k], trace.wheels[k].left, trace.wheels[k].right, estimate.x,
                                 estimate.y, estimate.heading, trace.command[k].v, trace.command[k].omega}) {
        out << ',' << csv_number(value);
      }
      out << ',' << to_string(trace.status[k]) << '\n';
    }
  }
}

}  // namespace formation::io
