#include "formation/io/run_output.hpp"

#include <array>
#include <cmath>

#include "formation/io/plan_output.hpp"

namespace formation::io {

nlohmann::json step_metrics_to_json(const StepMetrics& metrics) {
  nlohmann::json json{{"steady_state_error", metrics.steady_state_error},
                      {"final_value", metrics.final_value},
                      {"rose", metrics.rose},
                      {"settled", metrics.settled}};
  // compute_step_metrics gives NaN exactly where a metric is undefined: a rise time for a response
  // that never rose, a settling time for one that never settled, an overshoot for a step of zero.
  // Any other non-finite value is left in, for require_finite_json to refuse.
  if (metrics.rose || !std::isnan(metrics.rise_time_s)) json["rise_time_s"] = metrics.rise_time_s;
  if (metrics.settled || !std::isnan(metrics.settling_time_s)) json["settling_time_s"] = metrics.settling_time_s;
  if (metrics.rose || metrics.settled || !std::isnan(metrics.overshoot_percent))
    json["overshoot_percent"] = metrics.overshoot_percent;
  return json;
}

namespace {

// min_distance_m only when two robots came within robot.min_separation: otherwise it was not watched.
nlohmann::json safety_to_json(const SafetySummary& safety) {
  nlohmann::json deadlocks = nlohmann::json::array();
  for (const Deadlock& d : safety.deadlocks)
    deadlocks.push_back({{"robot", d.robot}, {"start_s", d.start_s}, {"end_s", d.end_s}});
  nlohmann::json json{{"enabled", safety.enabled},
                      {"interventions", safety.interventions},
                      {"blocked", safety.blocked},
                      {"time_share", safety.time_share},
                      {"max_dv_mps", safety.max_dv_mps},
                      {"max_domega_radps", safety.max_domega_radps},
                      {"deadlock_count", safety.deadlock_count},
                      {"deadlocks", deadlocks}};
  if (safety.min_distance_m) json["min_distance_m"] = *safety.min_distance_m;
  return json;
}

}  // namespace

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
    pairs.push_back({{"a", p.a},
                     {"b", p.b},
                     {"desired_m", p.desired_m},
                     {"rms_error_m", p.rms_error_m},
                     {"max_error_m", p.max_error_m}});
  }
  nlohmann::json faults = nlohmann::json::array();
  for (const FaultRecovery& f : summary.faults) {
    nlohmann::json fault{{"kind", f.kind},
                         {"description", f.description},
                         {"time_s", f.time_s},
                         {"peak_error_m", f.peak_error_m},
                         {"recovered", f.recovery_time_s.has_value()}};
    if (f.recovery_time_s) fault["recovery_time_s"] = *f.recovery_time_s;
    faults.push_back(fault);
  }
  const auto proximity = [](const ProximityEvents& events) {
    nlohmann::json list = nlohmann::json::array();
    for (const ProximityEvent& e : events.events) {
      list.push_back({{"a", e.a},
                      {"b", e.b},
                      {"time_s", e.time_s},
                      {"closest_m", e.closest_m},
                      {"closest_time_s", e.closest_time_s}});
    }
    return nlohmann::json{{"limit_m", events.limit_m}, {"count", events.count}, {"events", list}};
  };
  const auto response = [](const StepResponse& pid, const StepResponse& feedforward, const char* unit) {
    return nlohmann::json{{"unit", unit},
                          {"target", pid.target},
                          {"with_pid", step_metrics_to_json(pid.metrics)},
                          {"without_pid", step_metrics_to_json(feedforward.metrics)}};
  };
  nlohmann::json document{
      {"duration_s", summary.duration_s},
      {"formation_rms_error_m", summary.formation_rms_error_m},
      {"robots", robots},
      {"pairs", pairs},
      {"faults", faults},
      {"near_misses", proximity(summary.near_misses)},
      {"collisions", proximity(summary.collisions)},
      {"safety", safety_to_json(summary.safety)},
      {"step_responses",
       {{"linear", response(summary.step_responses.linear_pid, summary.step_responses.linear_feedforward, "m/s")},
        {"angular",
         response(summary.step_responses.angular_pid, summary.step_responses.angular_feedforward, "rad/s")}}}};
  if (const std::optional<ObstacleSummary>& o = summary.obstacles) {
    document["obstacle_collisions"] = proximity(o->collisions);
    document["obstacle_clearance"] = {{"robot", o->robot},           {"to", o->to},
                                      {"time_s", o->time_s},         {"position", {o->position.x(), o->position.y()}},
                                      {"distance_m", o->distance_m}, {"clearance_m", o->clearance_m}};
  }
  return document;
}

namespace {

constexpr std::array<const char*, 17> kRobotColumns{"x_ref", "y_ref",   "heading_ref", "v_ref", "omega_ref", "x",
                                                    "y",     "heading", "v",           "omega", "v_left",    "v_right",
                                                    "x_est", "y_est",   "heading_est", "v_cmd", "omega_cmd"};

std::array<double, kRobotColumns.size()> robot_row(const RobotSample& step) {
  const ReferenceState& ref = step.reference;
  return {ref.x,
          ref.y,
          ref.heading,
          ref.v,
          ref.omega,
          step.truth.x,
          step.truth.y,
          step.truth.heading,
          step.v,
          step.omega,
          step.wheels.left,
          step.wheels.right,
          step.estimate.x,
          step.estimate.y,
          step.estimate.heading,
          step.command.v,
          step.command.omega};
}

}  // namespace

RobotsCsvWriter::RobotsCsvWriter(std::ostream& out, std::vector<std::string> names, std::size_t steps,
                                 RowSelection rows, bool lookahead_columns)
    : out_(out),
      names_(std::move(names)),
      steps_(steps),
      rows_(std::move(rows)),
      lookahead_columns_(lookahead_columns) {
  out_ << "t,robot";
  for (const char* column : kRobotColumns) out_ << ',' << column;
  out_ << (lookahead_columns_ ? ",status,x_look,y_look\n" : ",status\n");
}

void RobotsCsvWriter::on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) {
  if (!rows_.has_sample(k, steps_)) return;
  if (!std::isfinite(t)) throw OutputError("robots.csv: t at sample " + std::to_string(k) + " is " + csv_number(t));
  for (std::size_t r = 0; r < robots.size(); ++r) {
    if (!rows_.has_robot(r)) continue;
    const auto row = robot_row(robots[r]);
    for (std::size_t c = 0; c < row.size(); ++c) {
      if (!std::isfinite(row[c])) {
        throw OutputError("robots.csv: " + std::string(kRobotColumns[c]) + " of " + names_[r] +
                          " at t = " + csv_number(t) + " s is " + csv_number(row[c]));
      }
    }
    out_ << csv_number(t) << ',' << csv_field(names_[r]);
    for (const double value : row) out_ << ',' << csv_number(value);
    out_ << ',' << csv_field(to_string(robots[r].status));
    if (lookahead_columns_) {
      // A robot that pursues nothing this step (waiting, braking) is steered toward its reference point.
      const RobotSample& step = robots[r];
      const Eigen::Vector2d look = step.lookahead.value_or(Eigen::Vector2d(step.reference.x, step.reference.y));
      for (int c = 0; c < 2; ++c) {
        if (!std::isfinite(look[c])) {
          throw OutputError(std::string("robots.csv: ") + (c == 0 ? "x_look" : "y_look") + " of " + names_[r] +
                            " at t = " + csv_number(t) + " s is " + csv_number(look[c]));
        }
      }
      out_ << ',' << csv_number(look.x()) << ',' << csv_number(look.y());
    }
    out_ << '\n';
  }
}

bool pursues(const Scenario& scenario) {
  return scenario.control.mode == ControlMode::closed_loop && scenario.control.law != TrackingLaw::kanayama;
}

void write_robots_csv(std::ostream& out, const SimResult& result, const RowSelection& rows, bool lookahead_columns) {
  std::vector<std::string> names;
  for (const RobotTrace& trace : result.robots) names.push_back(trace.name);
  RobotsCsvWriter writer(out, std::move(names), result.times.size(), rows, lookahead_columns);
  replay(result, writer);
}

}  // namespace formation::io
