#include "formation/report/report_data.hpp"

#include <algorithm>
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
  PlanSampler sampler(plan);
  const std::vector<ReferenceState>& start = sampler.at(0.0);
  for (const auto& [a, b] : formation_pairs(plan)) {
    const ReferenceState& sa = start[a];
    const ReferenceState& sb = start[b];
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

// Reference columns shared by plans and runs, of one robot's drawn samples.
nlohmann::json reference_series(const std::vector<ReferenceState>& states, const std::vector<PaperVelocity>& paper) {
  const auto column = [](const auto& samples, auto get) {
    nlohmann::json values = nlohmann::json::array();
    for (const auto& sample : samples) values.push_back(get(sample));
    return values;
  };
  return {{"x_ref", column(states, [](const ReferenceState& s) { return s.x; })},
          {"y_ref", column(states, [](const ReferenceState& s) { return s.y; })},
          {"heading_ref", column(states, [](const ReferenceState& s) { return s.heading; })},
          {"v_ref", column(states, [](const ReferenceState& s) { return s.v; })},
          {"omega_ref", column(states, [](const ReferenceState& s) { return s.omega; })},
          {"v_left_ref", column(states, [](const ReferenceState& s) { return s.v_left; })},
          {"v_right_ref", column(states, [](const ReferenceState& s) { return s.v_right; })},
          {"v_paper", column(paper, [](const PaperVelocity& p) { return p.v; })},
          {"omega_paper", column(paper, [](const PaperVelocity& p) { return p.omega; })},
          {"v_left_paper", column(paper, [](const PaperVelocity& p) { return p.v_left; })},
          {"v_right_paper", column(paper, [](const PaperVelocity& p) { return p.v_right; })}};
}

// The formation_pairs among the drawn robots.
std::vector<std::pair<std::size_t, std::size_t>> drawn_pairs(const Plan& plan) {
  std::vector<std::pair<std::size_t, std::size_t>> pairs = formation_pairs(plan);
  std::erase_if(pairs, [](const auto& pair) { return pair.second >= kMaxDrawnRobots; });
  return pairs;
}

// Robot r's paper velocities at the drawn samples: the plan's grid, and at rest past the plan's end.
std::vector<PaperVelocity> drawn_paper(const Plan& plan, std::size_t r, const std::vector<std::size_t>& indices) {
  std::vector<PaperVelocity> paper;
  paper.reserve(indices.size());
  for (const std::size_t k : indices) paper.push_back(k < plan.times.size() ? paper_velocity_at(plan, r, k) : PaperVelocity{});
  return paper;
}

}  // namespace

nlohmann::json plan_report_data(const Scenario& scenario, const Plan& plan, const std::string& title) {
  nlohmann::json data = common(scenario, plan, "plan", title);
  const std::vector<std::size_t> indices = decimated(plan.times.size());
  const nlohmann::json t = series(indices, [&](std::size_t k) { return plan.times[k]; });
  data["series"] = nlohmann::json::object();
  for (std::size_t r = 0; r < std::min(plan.robots.size(), kMaxDrawnRobots); ++r) {
    std::vector<ReferenceState> states;
    states.reserve(indices.size());
    for (const std::size_t k : indices) states.push_back(reference_at(plan, r, plan.times[k]));
    nlohmann::json columns = reference_series(states, drawn_paper(plan, r, indices));
    columns["t"] = t;
    data["series"][plan.robots[r].name] = columns;
  }
  nlohmann::json pair_errors{{"t", t}};
  for (const auto& [a, b] : drawn_pairs(plan)) {
    const auto distance = [&](double time) {
      const ReferenceState sa = reference_at(plan, a, time);
      const ReferenceState sb = reference_at(plan, b, time);
      return std::hypot(sa.x - sb.x, sa.y - sb.y);
    };
    const double desired = distance(0.0);
    pair_errors[plan.robots[a].name + "-" + plan.robots[b].name] =
        series(indices, [&](std::size_t k) { return distance(plan.times[k]) - desired; });
  }
  data["pair_errors"] = pair_errors;
  return data;
}

DrawnRun::DrawnRun(const Plan& plan, std::size_t steps) : indices_(decimated(steps)) {
  result_.robots.resize(plan.robots.size());
  for (std::size_t r = 0; r < plan.robots.size(); ++r) result_.robots[r].name = plan.robots[r].name;
}

void DrawnRun::on_step(std::size_t k, double t, const std::vector<RobotStep>& robots) {
  if (next_ >= indices_.size() || indices_[next_] != k) return;
  ++next_;
  result_.times.push_back(t);
  for (std::size_t r = 0; r < std::min(robots.size(), kMaxDrawnRobots); ++r) {
    RobotTrace& trace = result_.robots[r];
    const RobotStep& step = robots[r];
    trace.reference.push_back(step.reference);
    trace.truth.push_back(step.truth);
    trace.v.push_back(step.v);
    trace.omega.push_back(step.omega);
    trace.wheels.push_back(step.wheels);
    trace.estimate.push_back(step.estimate);
  }
}

nlohmann::json run_report_data(const Scenario& scenario, const Plan& plan, const DrawnRun& drawn, const RunSummary& summary,
                               const std::string& title) {
  nlohmann::json data = common(scenario, plan, "run", title);
  const SimResult& result = drawn.result();
  // The drawn steps, by their place in `result`; their step numbers are drawn.indices().
  std::vector<std::size_t> indices(result.times.size());
  for (std::size_t j = 0; j < indices.size(); ++j) indices[j] = j;
  const nlohmann::json t = series(indices, [&](std::size_t k) { return result.times[k]; });
  data["series"] = nlohmann::json::object();
  for (std::size_t r = 0; r < std::min(result.robots.size(), kMaxDrawnRobots); ++r) {
    const RobotTrace& trace = result.robots[r];
    std::vector<ReferenceState> states;
    states.reserve(indices.size());
    for (const std::size_t k : indices) states.push_back(trace.reference[k]);
    nlohmann::json columns = reference_series(states, drawn_paper(plan, r, drawn.indices()));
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
  for (const auto& [a, b] : drawn_pairs(plan)) {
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
