#include "formation/io/run_files.hpp"

#include <sstream>

#include "formation/core/angles.hpp"
#include "formation/io/plan_output.hpp"
#include "formation/io/run_output.hpp"

namespace formation::io {

OutputFiles plan_files(const Plan& plan) {
  std::ostringstream csv;
  write_plan_csv(csv, plan);
  return {{"plan.json", plan_to_json(plan).dump(2) + "\n"}, {"plan.csv", csv.str()}};
}

OutputFiles run_files(const Plan& plan, const SimResult& result, const RunSummary& summary) {
  OutputFiles files = plan_files(plan);
  std::ostringstream robots;
  write_robots_csv(robots, result);
  files.emplace_back("robots.csv", robots.str());
  files.emplace_back("summary.json", summary_to_json(summary).dump(2) + "\n");
  return files;
}

std::string write_output_files(const std::filesystem::path& out_dir, const OutputFiles& files) {
  std::filesystem::create_directories(out_dir);
  std::string names;
  for (const auto& [name, text] : files) {
    write_file_atomically(out_dir / name, text);
    names += (names.empty() ? "" : ", ") + (out_dir / name).string();
  }
  return names;
}

void print_plan_summary(const Plan& plan, std::ostream& out) {
  const auto& profile = plan.profile();
  out.setf(std::ios::fixed);
  out.precision(2);
  out << "path: " << to_string(plan.path().kind()) << ", " << plan.leader.arc().length() << " m\n"
      << "profile: " << to_string(profile.kind()) << ", accelerate to " << profile.peak_speed() << " m/s by "
      << profile.accel_time() << " s, decelerate from " << profile.cruise_end() << " s, stop at "
      << profile.duration() << " s\n";
  if (plan.time_scaling.applied) {
    out << "time scaling: the leader slows where a robot would break a limit; " << plan.time_scaling.original_duration_s
        << " s -> " << profile.duration() << " s (+" << profile.duration() - plan.time_scaling.original_duration_s
        << " s)\n";
  }
  if (plan.robots.size() > 1) {
    out << "closest approach: " << plan.closest.a << " and " << plan.closest.b << ", " << plan.closest.distance_m
        << " m at t = " << plan.closest.time_s << " s (minimum " << plan.params.robot.min_separation << " m)\n";
  }
  for (const auto& robot : plan.robots) {
    out << "  " << robot.name << ": max speed " << robot.max_speed << " m/s, max wheel speed "
        << robot.max_wheel_speed << " m/s (limit " << plan.params.robot.max_wheel_speed << ")"
        << (robot.feasible() ? ", feasible\n" : ", INFEASIBLE\n");
    for (const auto& violation : robot.violations) out << "    " << violation.describe(robot.name) << "\n";
  }
}

void print_run_summary(const RunSummary& summary, std::ostream& out) {
  out.setf(std::ios::fixed);
  out.precision(3);
  out << "run: " << summary.duration_s << " s simulated; formation distance error RMS "
      << summary.formation_rms_error_m << " m\n";
  for (const auto& robot : summary.robots) {
    out << "  " << robot.name << ": tracking RMSE " << robot.position_rmse_m << " m (max " << robot.position_max_m
        << "), UWB RMSE " << robot.uwb_rmse_m << " m, estimate RMSE " << robot.estimate_rmse_m << " m\n";
  }
  for (const auto& pair : summary.pairs) {
    out << "  distance " << pair.a << "-" << pair.b << " (" << pair.desired_m << " m): RMS error " << pair.rms_error_m
        << " m, max " << pair.max_error_m << " m\n";
  }
  const auto& steps = summary.steps;
  out << "  wheel steps, steady-state error with/without PID: linear " << steps.linear_pid.metrics.steady_state_error
      << " / " << steps.linear_feedforward.metrics.steady_state_error << " m/s, angular "
      << rad_to_deg(steps.angular_pid.metrics.steady_state_error) << " / "
      << rad_to_deg(steps.angular_feedforward.metrics.steady_state_error) << " deg/s\n";
  for (const auto& fault : summary.faults) {
    out << "  fault at " << fault.time_s << " s: " << fault.description << ": ";
    if (fault.recovery_time_s) {
      out << "recovered in " << *fault.recovery_time_s << " s\n";
    } else {
      out << "did not recover\n";
    }
  }
}

}  // namespace formation::io
