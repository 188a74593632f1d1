#include "formation/io/plan_output.hpp"

#include <array>
#include <charconv>
#include <cmath>

namespace formation::io {

std::string csv_number(double value) {
  if (!std::isfinite(value)) return std::isnan(value) ? "nan" : (value > 0 ? "inf" : "-inf");
  if (value == 0.0) return "0";  // never "-0"
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return {buffer, result.ptr};
}

std::string csv_field(std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(text);
  std::string quoted = "\"";
  for (const char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + '"';
}

namespace {

void find_non_finite(const nlohmann::json& node, const std::string& path, std::string_view file) {
  if (node.is_number_float()) {
    const double value = node.get<double>();
    if (!std::isfinite(value)) {
      throw OutputError(std::string(file) + ": " + (path.empty() ? "the document" : path) + " is " + csv_number(value));
    }
  } else if (node.is_object()) {
    for (const auto& [key, child] : node.items()) find_non_finite(child, path.empty() ? key : path + "." + key, file);
  } else if (node.is_array()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      const nlohmann::json& child = node[i];
      const auto name = child.is_object() ? child.find("name") : child.end();
      const bool named = child.is_object() && name != child.end() && name->is_string();
      find_non_finite(child, path + "[" + (named ? name->get<std::string>() : std::to_string(i)) + "]", file);
    }
  }
}

constexpr std::array<const char*, 13> kPlanColumns{
    "x",       "y",     "heading", "v",           "omega",        "curvature",    "v_left",
    "v_right", "accel", "v_paper", "omega_paper", "v_left_paper", "v_right_paper"};

std::array<double, kPlanColumns.size()> plan_row(const ReferenceState& s, const PaperVelocity& p) {
  return {s.x,       s.y,     s.heading, s.v,     s.omega,  s.curvature, s.v_left,
          s.v_right, s.accel, p.v,       p.omega, p.v_left, p.v_right};
}

}  // namespace

void require_finite_json(const nlohmann::json& document, std::string_view file) { find_non_finite(document, "", file); }

nlohmann::json plan_to_json(const Plan& plan) {
  nlohmann::json path{{"kind", to_string(plan.path().kind())},
                      {"length_m", plan.leader.arc().length()},
                      {"segments", plan.path().segment_count()}};
  if (const auto& a = plan.path().cubic_coefficients()) path["coefficients"] = {(*a)[0], (*a)[1], (*a)[2], (*a)[3]};
  const MotionProfile& profile = plan.profile();
  nlohmann::json robots = nlohmann::json::array();
  for (const RobotPlan& robot : plan.robots) {
    nlohmann::json violations = nlohmann::json::array();
    for (const Violation& v : robot.violations) {
      violations.push_back({{"kind", to_string(v.kind)},
                            {"first_time_s", v.first_time_s},
                            {"value", v.first_value},
                            {"worst_time_s", v.worst_time_s},
                            {"worst_value", v.worst_value},
                            {"limit", v.limit},
                            {"message", v.describe(robot.name)}});
    }
    nlohmann::json entry{{"name", robot.name},
                         {"offset", {robot.offset.x(), robot.offset.y()}},
                         {"max_speed_mps", robot.max_speed},
                         {"max_wheel_speed_mps", robot.max_wheel_speed},
                         {"wheel_speed_limit_mps", plan.params.robot.max_wheel_speed},
                         {"feasible", robot.feasible() && !(robot.clearance && robot.clearance->breach)},
                         {"violations", violations}};
    if (!robot.parent.empty()) entry["leader"] = robot.parent;
    if (robot.clearance) {
      const auto point = [](const ClearancePoint& p) {
        return nlohmann::json{{"time_s", p.time_s},
                              {"position", {p.position.x(), p.position.y()}},
                              {"distance_m", p.distance_m},
                              {"clearance_m", p.clearance_m},
                              {"to", p.to}};
      };
      nlohmann::json clearance = point(robot.clearance->least);
      clearance["required_m"] = plan.params.robot.clearance;
      if (robot.clearance->breach) clearance["first_breach"] = point(*robot.clearance->breach);
      entry["clearance"] = clearance;
    }
    robots.push_back(entry);
  }
  nlohmann::json document{
      {"path", path},
      {"profile",
       {{"kind", to_string(profile.kind())},
        {"accel_time_s", profile.accel_time()},
        {"cruise_end_s", profile.cruise_end()},
        {"duration_s", profile.duration()},
        {"peak_speed_mps", profile.peak_speed()},
        {"max_accel_mps2", profile.max_accel()}}},
      {"time_scaling",
       {{"mode", to_string(plan.params.leader.time_scaling)},
        {"applied", plan.time_scaling.applied},
        {"original_duration_s", plan.time_scaling.applied ? plan.time_scaling.original_duration_s : profile.duration()},
        {"extra_time_s", plan.time_scaling.applied ? profile.duration() - plan.time_scaling.original_duration_s : 0.0},
        {"iterations", plan.time_scaling.iterations}}},
      {"refusals", plan.refusals()},
      {"samples", plan.times.size()},
      {"dt_s", plan.params.dt},
      {"feasible", plan.is_drivable()},
      {"robots", robots}};
  if (!plan.transitions.empty()) {
    nlohmann::json transitions = nlohmann::json::array();
    for (const PlannedTransition& t : plan.transitions) {
      transitions.push_back({{"start_s", t.start_s}, {"end_s", t.end_s}, {"at_s_m", t.at_s_m}, {"shape", t.shape}});
    }
    document["transitions"] = transitions;
  }
  // A single robot has no pair, so no closest approach: the key is left out rather than null.
  if (plan.robots.size() > 1) {
    document["closest_approach"] = {{"a", plan.closest.a},
                                    {"b", plan.closest.b},
                                    {"time_s", plan.closest.time_s},
                                    {"distance_m", plan.closest.distance_m},
                                    {"min_separation_m", plan.params.robot.min_separation}};
  }
  return document;
}

void write_plan_csv(std::ostream& out, const Plan& plan, const RowSelection& rows) {
  out << "t,robot";
  for (const char* column : kPlanColumns) out << ',' << column;
  out << '\n';
  PlanSampler sampler(plan);
  PaperSampler paper(plan);
  for (std::size_t k = 0; k < plan.times.size(); ++k) {
    if (!rows.has_sample(k, plan.times.size())) continue;
    const std::vector<ReferenceState>& references = sampler.at(plan.times[k]);
    const std::vector<PaperVelocity>& papers = paper.at(k);
    for (std::size_t r = 0; r < plan.robots.size(); ++r) {
      if (!rows.has_robot(r)) continue;
      const RobotPlan& robot = plan.robots[r];
      const double t = references[r].t;
      if (!std::isfinite(t)) {
        throw OutputError("plan.csv: t of " + robot.name + " at sample " + std::to_string(k) + " is " + csv_number(t));
      }
      const auto row = plan_row(references[r], papers[r]);
      for (std::size_t c = 0; c < row.size(); ++c) {
        if (!std::isfinite(row[c])) {
          throw OutputError("plan.csv: " + std::string(kPlanColumns[c]) + " of " + robot.name +
                            " at t = " + csv_number(t) + " s is " + csv_number(row[c]));
        }
      }
      out << csv_number(t) << ',' << csv_field(robot.name);
      for (const double value : row) out << ',' << csv_number(value);
      out << '\n';
    }
  }
}

}  // namespace formation::io
