#pragma once
// The measured quality of a run (the paper's Fig. 7, 8, 10–15): tracking, localization, formation
// distances, velocity errors, wheel step responses and fault recovery.

#include <optional>
#include <string>
#include <vector>

#include "formation/drive/step_response.hpp"
#include "formation/sim/simulator.hpp"

namespace formation {

struct RobotMetrics {
  std::string name;
  double position_rmse_m{0.0};  ///< true position against the plan's reference
  double position_max_m{0.0};
  double heading_rmse_rad{0.0};
  double uwb_rmse_m{0.0};       ///< UWB fixes against the true position (Fig. 7)
  double uwb_max_m{0.0};
  double estimate_rmse_m{0.0};  ///< fused estimate against the true position
  double estimate_max_m{0.0};
  double v_rmse_mps{0.0};       ///< true v against the reference (Fig. 10–11)
  double omega_rmse_radps{0.0};
  std::size_t fixes{0};
  std::size_t failed_fixes{0};  ///< fixes whose status was not ok
};

struct PairMetrics {
  std::string a;
  std::string b;
  double desired_m{0.0};       ///< the planned distance at t = 0 (constant in a rigid formation)
  double rms_error_m{0.0};     ///< of |p_a − p_b| against the planned distance at each time (Fig. 8)
  double max_error_m{0.0};
};

struct FaultRecovery {
  std::string kind;          ///< push, anchor_failure, outliers
  std::string description;
  double time_s{0.0};
  std::optional<double> recovery_time_s;  ///< empty when the run ended before it recovered
  double peak_error_m{0.0};
};

struct StepResponseSet {
  StepResponse linear_pid;
  StepResponse linear_feedforward;
  StepResponse angular_pid;
  StepResponse angular_feedforward;
};

struct RunSummary {
  double duration_s{0.0};
  std::vector<RobotMetrics> robots;
  std::vector<PairMetrics> pairs;
  double formation_rms_error_m{0.0};  ///< RMS over all pairs and times
  std::vector<FaultRecovery> faults;
  StepResponseSet steps;
};

/// The pairs whose distance is reported: all pairs of a small formation; in a larger one each robot
/// with its parent and with its nearest neighbour, so that the count grows linearly.
[[nodiscard]] std::vector<std::pair<std::size_t, std::size_t>> formation_pairs(const Plan& plan);

/// Linear and angular velocity steps of the scenario's simulated drive with and without PID (Fig. 12–15):
/// a step to leader.max_speed and to the same speed over a 2 m radius as a turn rate.
[[nodiscard]] StepResponseSet wheel_step_responses(const Scenario& scenario);

/// Each robot's tracking, localization and velocity errors over the run.
[[nodiscard]] std::vector<RobotMetrics> robot_metrics(const SimResult& result);

/// The distance errors of the formation_pairs and their RMS over all pairs and times.
struct FormationMetrics {
  std::vector<PairMetrics> pairs;
  double rms_error_m{0.0};
};
[[nodiscard]] FormationMetrics formation_metrics(const Plan& plan, const SimResult& result);

/// How long each of the scenario's faults took to recover from.
[[nodiscard]] std::vector<FaultRecovery> fault_recoveries(const Scenario& scenario, const Plan& plan,
                                                          const SimResult& result);

/// Everything above, and the wheel step responses of the scenario's drive.
[[nodiscard]] RunSummary summarize(const Scenario& scenario, const Plan& plan, const SimResult& result);

}  // namespace formation
