#include "formation/report/report_data.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "formation/core/proximity.hpp"
#include "formation/io/plan_output.hpp"
#include "formation/io/run_output.hpp"
#include "formation/io/scenario_file.hpp"

namespace formation::report {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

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

nlohmann::json common(const io::ScenarioFile& file, const Plan& plan, const std::string& kind,
                      const std::string& title) {
  const Scenario& scenario = file.scenario;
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
    pairs.push_back(
        {{"a", plan.robots[a].name}, {"b", plan.robots[b].name}, {"desired_m", std::hypot(sa.x - sb.x, sa.y - sb.y)}});
  }
  return {{"kind", kind},
          {"title", title},
          {"scenario", io::scenario_to_json(file)},
          {"plan", io::plan_to_json(plan)},
          {"start", pose_json(scenario.leader.start)},
          {"goal", pose_json(scenario.leader.goal)},
          {"anchors", anchors},
          {"robots", robots},
          {"pairs", pairs}};
}

// `value` to the nearest multiple of `step` (1e-3: dividing by 1000 gives the double nearest to the decimal);
// never -0, which the page would spell "-0.0".
double rounded(double value, double step) {
  const double scale = std::round(1.0 / step);
  return std::isfinite(value) ? std::round(value * scale) / scale + 0.0 : value;
}

// The swarm member: the frames' times, then per frame one value per robot of x, y and heading.
nlohmann::json swarm_json(const std::vector<double>& times, const std::vector<Pose2>& poses, std::size_t robots) {
  nlohmann::json x = nlohmann::json::array();
  nlohmann::json y = nlohmann::json::array();
  nlohmann::json heading = nlohmann::json::array();
  for (std::size_t f = 0; f < times.size(); ++f) {
    nlohmann::json fx = nlohmann::json::array();
    nlohmann::json fy = nlohmann::json::array();
    nlohmann::json fh = nlohmann::json::array();
    fx.get_ref<nlohmann::json::array_t&>().reserve(robots);
    fy.get_ref<nlohmann::json::array_t&>().reserve(robots);
    fh.get_ref<nlohmann::json::array_t&>().reserve(robots);
    for (std::size_t r = 0; r < robots; ++r) {
      const Pose2& p = poses[f * robots + r];
      fx.push_back(p.x);
      fy.push_back(p.y);
      fh.push_back(p.heading);
    }
    x.push_back(std::move(fx));
    y.push_back(std::move(fy));
    heading.push_back(std::move(fh));
  }
  return {{"t", times}, {"x", std::move(x)}, {"y", std::move(y)}, {"heading", std::move(heading)}};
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
  for (const std::size_t k : indices)
    paper.push_back(k < plan.times.size() ? paper_velocity_at(plan, r, k) : PaperVelocity{});
  return paper;
}

}  // namespace

std::vector<std::size_t> swarm_frames(std::size_t count, std::size_t robots) {
  if (robots <= kMaxDrawnRobots || count == 0) return {};
  const std::size_t frames =
      std::min({kMaxSwarmFrames, std::max<std::size_t>(2, kMaxSwarmNumbers / (3 * robots)), count});
  if (frames == 1) return {0};
  std::vector<std::size_t> indices(frames);
  // Rounded to the nearest step; distinct because count - 1 >= frames - 1.
  for (std::size_t j = 0; j < frames; ++j) indices[j] = (j * (count - 1) + (frames - 1) / 2) / (frames - 1);
  return indices;
}

Pose2 swarm_pose(const Pose2& pose) {
  return {rounded(pose.x, kSwarmPositionStep), rounded(pose.y, kSwarmPositionStep),
          rounded(pose.heading, kSwarmHeadingStep)};
}

namespace {

// The room each drawn reference's footprint keeps from the nearest obstacle or arena wall (Plan.clearance).
nlohmann::json clearance_series(const Plan& plan, const std::vector<ReferenceState>& states) {
  nlohmann::json values = nlohmann::json::array();
  for (const ReferenceState& s : states) {
    values.push_back(plan.obstacles->nearest({s.x, s.y}).distance - plan.params.robot.radius);
  }
  return values;
}

}  // namespace

nlohmann::json plan_report_data(const io::ScenarioFile& file, const Plan& plan, const std::string& title) {
  nlohmann::json data = common(file, plan, "plan", title);
  const std::vector<std::size_t> indices = decimated(plan.times.size());
  const nlohmann::json t = series(indices, [&](std::size_t k) { return plan.times[k]; });
  data["series"] = nlohmann::json::object();
  for (std::size_t r = 0; r < std::min(plan.robots.size(), kMaxDrawnRobots); ++r) {
    std::vector<ReferenceState> states;
    states.reserve(indices.size());
    for (const std::size_t k : indices) states.push_back(reference_at(plan, r, plan.times[k]));
    nlohmann::json columns = reference_series(states, drawn_paper(plan, r, indices));
    columns["t"] = t;
    if (plan.obstacles) columns["clearance_ref"] = clearance_series(plan, states);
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
  if (const std::vector<std::size_t> frames = swarm_frames(plan.times.size(), plan.robots.size()); !frames.empty()) {
    std::vector<double> times;
    std::vector<Pose2> poses;
    times.reserve(frames.size());
    poses.reserve(frames.size() * plan.robots.size());
    PlanSampler sampler(plan);
    for (const std::size_t k : frames) {
      times.push_back(plan.times[k]);
      for (const ReferenceState& s : sampler.at(plan.times[k])) poses.push_back(swarm_pose({s.x, s.y, s.heading}));
    }
    data["swarm"] = swarm_json(times, poses, plan.robots.size());
  }
  return data;
}

DrawnRun::DrawnRun(const Plan& plan, std::size_t steps)
    : indices_(decimated(steps)), swarm_indices_(swarm_frames(steps, plan.robots.size())) {
  result_.robots.resize(plan.robots.size());
  for (std::size_t r = 0; r < plan.robots.size(); ++r) result_.robots[r].name = plan.robots[r].name;
  swarm_times_.reserve(swarm_indices_.size());
  swarm_poses_.reserve(swarm_indices_.size() * plan.robots.size());
  open_marks_.resize(std::min(plan.robots.size(), kMaxDrawnRobots));
  acting_.resize(open_marks_.size(), false);
}

void DrawnRun::on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) {
  if (swarm_next_ < swarm_indices_.size() && swarm_indices_[swarm_next_] == k) {
    ++swarm_next_;
    swarm_times_.push_back(t);
    const std::size_t count = result_.robots.size();  // one pose per plan robot, whatever the call holds
    for (std::size_t r = 0; r < count; ++r) {
      swarm_poses_.push_back(r < robots.size() ? swarm_pose(robots[r].truth) : Pose2{kNaN, kNaN, kNaN});
    }
  }
  // Every step counts for the marks, not only the drawn ones: a stretch of a few steps is still marked.
  for (std::size_t r = 0; r < std::min(robots.size(), open_marks_.size()); ++r) {
    const bool acting = robots[r].safety != SafetyAction::none;
    if (acting && !acting_[r]) {
      ++mark_count_;
      if (marks_.size() < kMaxSafetyMarks) {
        open_marks_[r] = marks_.size();
        marks_.push_back({r, t, t, robots[r].truth, false});
      }
    }
    if (!acting) open_marks_[r].reset();
    if (acting && open_marks_[r]) {
      SafetyMark& mark = marks_[*open_marks_[r]];
      mark.end_s = t;
      mark.blocked = mark.blocked || robots[r].safety == SafetyAction::blocked;
    }
    acting_[r] = acting;
  }
  if (next_ >= indices_.size() || indices_[next_] != k) return;
  ++next_;
  result_.times.push_back(t);
  for (std::size_t r = 0; r < std::min(robots.size(), kMaxDrawnRobots); ++r) result_.robots[r].push(robots[r]);
  if (robots.size() >= 2) {
    positions_.clear();
    for (const RobotSample& robot : robots) positions_.emplace_back(robot.truth.x, robot.truth.y);
    min_distances_.push_back(min_pair_distance(positions_));
  }
}

nlohmann::json run_report_data(const io::ScenarioFile& file, const Plan& plan, const DrawnRun& drawn,
                               const RunSummary& summary, const std::string& title) {
  const Scenario& scenario = file.scenario;
  nlohmann::json data = common(file, plan, "run", title);
  data["law"] =
      scenario.control.mode == ControlMode::open_loop ? std::string("open_loop") : to_string(scenario.control.law);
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
    if (std::any_of(trace.lookahead.begin(), trace.lookahead.end(), [](const auto& p) { return p.has_value(); })) {
      const auto look = [&](int c) {
        return series(indices, [&, c](std::size_t k) {
          return trace.lookahead[k] ? nlohmann::json((*trace.lookahead[k])[c]) : nlohmann::json();
        });
      };
      columns["x_look"] = look(0);
      columns["y_look"] = look(1);
    }
    if (plan.obstacles) {
      columns["clearance_ref"] = clearance_series(plan, states);
      columns["clearance"] = series(indices, [&](std::size_t k) {
        return plan.obstacles->nearest({trace.truth[k].x, trace.truth[k].y}).distance - plan.params.robot.radius;
      });
    }
    data["series"][trace.name] = columns;
  }
  nlohmann::json pair_errors{{"t", t}};
  for (const auto& [a, b] : drawn_pairs(plan)) {
    const RobotTrace& ta = result.robots[a];
    const RobotTrace& tb = result.robots[b];
    pair_errors[ta.name + "-" + tb.name] =
        series(indices, [&](std::size_t k) { return pair_distance_error(ta.sample(k), tb.sample(k)); });
  }
  data["pair_errors"] = pair_errors;
  const auto response = [](const StepResponse& pid, const StepResponse& feedforward, const char* unit) {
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
  data["step_responses"] = {
      {"linear", response(summary.step_responses.linear_pid, summary.step_responses.linear_feedforward, "m/s")},
      {"angular", response(summary.step_responses.angular_pid, summary.step_responses.angular_feedforward, "rad/s")}};
  data["summary"] = io::summary_to_json(summary);
  if (!drawn.swarm_times().empty()) {
    data["swarm"] = swarm_json(drawn.swarm_times(), drawn.swarm_poses(), result.robots.size());
  }
  if (!drawn.min_distances().empty()) {
    nlohmann::json marks = nlohmann::json::array();
    for (const SafetyMark& mark : drawn.safety_marks()) {
      marks.push_back({{"robot", result.robots[mark.robot].name},
                       {"start_s", mark.start_s},
                       {"end_s", mark.end_s},
                       {"x", mark.where.x},
                       {"y", mark.where.y},
                       {"blocked", mark.blocked}});
    }
    const double contact = 2.0 * plan.params.robot.radius;
    data["safety"] = {{"t", t},
                      {"min_distance_m", series(indices, [&](std::size_t k) { return drawn.min_distances()[k]; })},
                      {"contact_m", contact},
                      {"safety_distance_m", contact + scenario.safety.margin},
                      {"marks", marks},
                      {"mark_count", drawn.safety_mark_count()}};
  }
  return data;
}

}  // namespace formation::report
