#include "formation/report/report_data.hpp"

#include <cmath>

#include "formation/io/plan_output.hpp"
#include "formation/io/run_output.hpp"
#include "formation/io/scenario_file.hpp"

namespace formation::report {

namespace {

// Every stride-th index, and always the last, so that the end of a run is drawn.
std::vector<std::size_t> decimated(std::size_t count) {
  const std::size_t stride = std::max<std::size_t>(1, (count + kMaxPointsPerSeries - 1) / kMaxPointsPerSeries);
  std::vector<std::size_t> indices;
  for (std::size_t k = 0; k < count; k += stride) indices.push_back(k);
  if (!indices.empty() && indices.back() + 1 != count) indices.push_back(count - 1);
  return indices;
}

template <class Get>
nlohmann::json series(const std::vector<std::size_t>& indices, Get get) {
  nlohmann::json values = nlohmann::json::array();
  for (const std::size_t k : indices) values.push_back(get(k));
  return values;
}

nlohmann::json pose_json(const Pose2& pose) { return {{"x", pose.x}, {"y", pose.y}, {"heading", pose.heading}}; }

nlohmann::json common(const Scenario& scenario, const Plan& plan, const std::string& kind, const std::string& title) {
  nlohmann::json anchors = nlohmann::json::array();
  for (const Eigen::Vector3d& a : scenario.uwb.anchors) anchors.push_back({a.x(), a.y(), a.z()});
  nlohmann::json robots = nlohmann::json::array();
  for (const RobotPlan& robot : plan.robots) robots.push_back(robot.name);
  nlohmann::json pairs = nlohmann::json::array();
  for (const auto& [a, b] : formation_pairs(plan)) {
    const ReferenceState& sa = plan.robots[a].states.front();
    const ReferenceState& sb = plan.robots[b].states.front();
    pairs.push_back({{"a", plan.robots[a].name}, {"b", plan.robots[b].name}, {"desired_m", std::hypot(sa.x - sb.x, sa.y - sb.y)}});
  }
  return {{"kind", kind},
          {"title", title},
          {"scenario", io::scenario_to_json(scenario)},
          {"plan", io::plan_to_json(plan)},
          {"start", pose_json(scenario.leader.start)},
          {"goal", pose_json(scenario.leader.goal)},
          {"anchors", anchors},
          {"robots", robots},
          {"pairs", pairs}};
}

// Reference columns shared by plans and runs: `state(r, k)` and `paper(r, k)` give robot r's sample k.
template <class State, class Paper>
nlohmann::json reference_series(const std::vector<std::size_t>& indices, State state, Paper paper) {
  return {{"x_ref", series(indices, [&](std::size_t k) { return state(k).x; })},
          {"y_ref", series(indices, [&](std::size_t k) { return state(k).y; })},
          {"heading_ref", series(indices, [&](std::size_t k) { return state(k).heading; })},
          {"v_ref", series(indices, [&](std::size_t k) { return state(k).v; })},
          {"omega_ref", series(indices, [&](std::size_t k) { return state(k).omega; })},
          {"v_left_ref", series(indices, [&](std::size_t k) { return state(k).v_left; })},
          {"v_right_ref", series(indices, [&](std::size_t k) { return state(k).v_right; })},
          {"v_paper", series(indices, [&](std::size_t k) { return paper(k).v; })},
          {"omega_paper", series(indices, [&](std::size_t k) { return paper(k).omega; })},
          {"v_left_paper", series(indices, [&](std::size_t k) { return paper(k).v_left; })},
          {"v_right_paper", series(indices, [&](std::size_t k) { return paper(k).v_right; })}};
}

}  // namespace

nlohmann::json plan_report_data(const Scenario& scenario, const Plan& plan, const std::string& title) {
  nlohmann::json data = common(scenario, plan, "plan", title);
  const std::vector<std::size_t> indices = decimated(plan.times.size());
  const nlohmann::json t = series(indices, [&](std::size_t k) { return plan.times[k]; });
  data["series"] = nlohmann::json::object();
  for (const RobotPlan& robot : plan.robots) {
    nlohmann::json columns = reference_series(
        indices, [&](std::size_t k) -> const ReferenceState& { return robot.states[k]; },
        [&](std::size_t k) -> const PaperVelocity& { return robot.paper[k]; });
    columns["t"] = t;
    data["series"][robot.name] = columns;
  }
  nlohmann::json pair_errors{{"t", t}};
  for (const auto& [a, b] : formation_pairs(plan)) {
    const auto& sa = plan.robots[a].states;
    const auto& sb = plan.robots[b].states;
    const double desired = std::hypot(sa.front().x - sb.front().x, sa.front().y - sb.front().y);
    pair_errors[plan.robots[a].name + "-" + plan.robots[b].name] =
        series(indices, [&](std::size_t k) { return std::hypot(sa[k].x - sb[k].x, sa[k].y - sb[k].y) - desired; });
  }
  data["pair_errors"] = pair_errors;
  return data;
}

nlohmann::json run_report_data(const Scenario& scenario, const Plan& plan, const SimResult& result, const RunSummary& summary,
                               const std::string& title) {
  nlohmann::json data = common(scenario, plan, "run", title);
  const std::vector<std::size_t> indices = decimated(result.times.size());
  const nlohmann::json t = series(indices, [&](std::size_t k) { return result.times[k]; });
  // The paper's velocities exist on the plan's grid; past the plan's end the robots are at rest.
  const auto paper_at = [&](std::size_t robot, std::size_t k) {
    const std::vector<PaperVelocity>& paper = plan.robots[robot].paper;
    return k < paper.size() ? paper[k] : PaperVelocity{};
  };
  data["series"] = nlohmann::json::object();
  for (std::size_t r = 0; r < result.robots.size(); ++r) {
    const RobotTrace& trace = result.robots[r];
    nlohmann::json columns = reference_series(
        indices, [&](std::size_t k) -> const ReferenceState& { return trace.reference[k]; },
        [&](std::size_t k) { return paper_at(r, k); });
    columns["t"] = t;
    columns["x"] = series(indices, [&](std::size_t k) { return trace.truth[k].x; });
    columns["y"] = series(indices, [&](std::size_t k) { return trace.truth[k].y; });
    columns["heading"] = series(indices, [&](std::size_t k) { return trace.truth[k].heading; });
    columns["v"] = series(indices, [&](std::size_t k) { return trace.v[k]; });
    columns["omega"] = series(indices, [&](std::size_t k) { return trace.omega[k]; });
    columns["v_left"] = series(indices, [&](std::size_t k) { return trace.wheels[k].left; });
    columns["v_right"] = series(indices, [&](std::size_t k) { return trace.wheels[k].right; });
    columns["x_est"] = series(indices, [&](std::size_t k) { return trace.estimate[k].x; });
    columns["y_est"] = series(indices, [&](std::size_t k) { return trace.estimate[k].y; });
    columns["heading_est"] = series(indices, [&](std::size_t k) { return trace.estimate[k].heading; });
    data["series"][trace.name] = columns;
  }
  nlohmann::json pair_errors{{"t", t}};
  for (const auto& [a, b] : formation_pairs(plan)) {
    const RobotTrace& ta = result.robots[a];
    const RobotTrace& tb = result.robots[b];
    pair_errors[ta.name + "-" + tb.name] = series(indices, [&](std::size_t k) {
      return std::hypot(ta.truth[k].x - tb.truth[k].x, ta.truth[k].y - tb.truth[k].y) -
             std::hypot(ta.reference[k].x - tb.reference[k].x, ta.reference[k].y - tb.reference[k].y);
    });
  }
  data["pair_errors"] = pair_errors;
  const auto step = [](const StepResponse& pid, const StepResponse& feedforward, const char* unit) {
    const bool linear = pid.kind == StepKind::linear;
    const auto& with = linear ? pid.linear_velocity : pid.angular_velocity;
    const auto& without = linear ? feedforward.linear_velocity : feedforward.angular_velocity;
    return nlohmann::json{{"unit", unit},
                          {"target", pid.target},
                          {"t", pid.time},
                          {"with_pid", with},
                          {"without_pid", without},
                          {"metrics",
                           {{"with_pid", io::step_metrics_to_json(pid.metrics)},
                            {"without_pid", io::step_metrics_to_json(feedforward.metrics)}}}};
  };
  data["step_responses"] = {{"linear", step(summary.steps.linear_pid, summary.steps.linear_feedforward, "m/s")},
                            {"angular", step(summary.steps.angular_pid, summary.steps.angular_feedforward, "rad/s")}};
  data["summary"] = io::summary_to_json(summary);
  return data;
}

}  // namespace formation::report
