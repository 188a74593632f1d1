#include "formation/io/plan_output.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace formation::io {

std::string csv_number(double value) {
  if (!std::isfinite(value)) return std::isnan(value) ? "nan" : (value > 0 ? "inf" : "-inf");
  if (value == 0.0) return "0";  // never "-0"
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return {buffer, result.ptr};
}

nlohmann::json plan_to_json(const Plan& plan) {
  nlohmann::json path{{"kind", to_string(plan.path().kind())}, {"length_m", plan.leader.arc().length()},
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
                         {"feasible", robot.feasible()},
                         {"violations", violations}};
    if (!robot.parent.empty()) entry["leader"] = robot.parent;
    robots.push_back(entry);
  }
  return {{"path", path},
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
            {"original_duration_s", plan.time_scaling.applied ? nlohmann::json(plan.time_scaling.original_duration_s)
                                                              : nlohmann::json(profile.duration())},
            {"extra_time_s", plan.time_scaling.applied ? profile.duration() - plan.time_scaling.original_duration_s : 0.0},
            {"iterations", plan.time_scaling.iterations}}},
          {"closest_approach",
           plan.robots.size() > 1 ? nlohmann::json{{"a", plan.closest.a},
                                                   {"b", plan.closest.b},
                                                   {"time_s", plan.closest.time_s},
                                                   {"distance_m", plan.closest.distance_m},
                                                   {"min_separation_m", plan.params.robot.min_separation}}
                                  : nlohmann::json(nullptr)},
          {"refusals", plan.refusals()},
          {"samples", plan.times.size()},
          {"dt_s", plan.params.dt},
          {"feasible", plan.is_drivable()},
          {"robots", robots}};
}

void write_plan_csv(std::ostream& out, const Plan& plan) {
  out << "t,robot,x,y,heading,v,omega,curvature,v_left,v_right,accel,v_paper,omega_paper,v_left_paper,v_right_paper\n";
  for (std::size_t k = 0; k < plan.times.size(); ++k) {
    for (const RobotPlan& robot : plan.robots) {
      const ReferenceState& s = robot.states[k];
      const PaperVelocity& p = robot.paper[k];
      out << csv_number(s.t) << ',' << robot.name;
      for (const double value : {s.x, s.y, s.heading, s.v, s.omega, s.curvature, s.v_left, s.v_right, s.accel, p.v,
                                 p.omega, p.v_left, p.v_right}) {
        out << ',' << csv_number(value);
      }
      out << '\n';
    }
  }
}

void write_file_atomically(const std::filesystem::path& file, const std::string& text) {
  const std::filesystem::path temporary = file.string() + ".partial";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(file.string() + ": cannot open for writing");
    out << text;
    if (!out.flush()) throw std::runtime_error(file.string() + ": write failed");
  }
  std::error_code error;
  std::filesystem::rename(temporary, file, error);
  if (error) throw std::runtime_error(file.string() + ": " + error.message());
}

}  // namespace formation::io
