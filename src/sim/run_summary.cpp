#include "formation/sim/run_summary.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace formation {

namespace {

struct Accumulator {
  double sum_squares{0.0};
  double max{0.0};
  std::size_t count{0};
  void add(double error) {
    sum_squares += error * error;
    max = std::max(max, std::abs(error));
    ++count;
  }
  [[nodiscard]] double rms() const { return count ? std::sqrt(sum_squares / static_cast<double>(count)) : 0.0; }
};

double distance(const Pose2& a, const Pose2& b) { return std::hypot(a.x - b.x, a.y - b.y); }
double distance(const ReferenceState& a, const ReferenceState& b) { return std::hypot(a.x - b.x, a.y - b.y); }
double distance(const Pose2& a, const ReferenceState& b) { return std::hypot(a.x - b.x, a.y - b.y); }

// First time at or after `from` when `error` stays within `tolerance` for `hold` seconds.
std::optional<double> recovered_at(const std::vector<double>& times, const std::vector<double>& error, double from,
                                   double tolerance, double hold) {
  std::optional<double> candidate;
  for (std::size_t k = 0; k < times.size(); ++k) {
    if (times[k] < from) continue;
    if (error[k] > tolerance) {
      candidate.reset();
    } else if (!candidate) {
      candidate = times[k];
    }
    if (candidate && times[k] - *candidate >= hold) return candidate;
  }
  return std::nullopt;
}

std::vector<double> tracking_error(const RobotTrace& trace) {
  std::vector<double> error(trace.truth.size());
  for (std::size_t k = 0; k < error.size(); ++k) error[k] = distance(trace.truth[k], trace.reference[k]);
  return error;
}

}  // namespace

std::vector<std::pair<std::size_t, std::size_t>> formation_pairs(const Plan& plan) {
  const std::size_t n = plan.robots.size();
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  constexpr std::size_t kAllPairsUpTo = 6;
  if (n <= kAllPairsUpTo) {
    for (std::size_t a = 0; a < n; ++a) {
      for (std::size_t b = a + 1; b < n; ++b) pairs.emplace_back(a, b);
    }
    return pairs;
  }
  const auto add = [&](std::size_t a, std::size_t b) {
    const std::pair<std::size_t, std::size_t> pair(std::min(a, b), std::max(a, b));
    if (std::find(pairs.begin(), pairs.end(), pair) == pairs.end()) pairs.emplace_back(pair);
  };
  for (std::size_t i = 1; i < n; ++i) {
    add(*plan.parent_of(i), i);
    std::size_t nearest = i;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < n; ++j) {
      const double d = j == i ? best : distance(plan.robots[i].states.front(), plan.robots[j].states.front());
      if (d < best) {
        best = d;
        nearest = j;
      }
    }
    add(i, nearest);
  }
  return pairs;
}

StepResponseSet wheel_step_responses(const Scenario& scenario) {
  const DriveParams simulated = scenario.motor.simulated_drive(scenario.robot.wheel_base);
  const double dt = scenario.sim.dt;
  constexpr double kDuration = 3.0;   // s: several closed-loop time constants
  constexpr double kTurnRate = 0.5;   // rad/s
  const auto run = [&](WheelControlMode mode, StepKind kind, double magnitude) {
    WheelDriverParams driver = scenario.wheel_driver();
    driver.mode = mode;
    return simulate_step_response(simulated, driver, kind, magnitude, dt, kDuration);
  };
  return {run(WheelControlMode::pid, StepKind::linear, scenario.leader.max_speed),
          run(WheelControlMode::feedforward_only, StepKind::linear, scenario.leader.max_speed),
          run(WheelControlMode::pid, StepKind::angular, kTurnRate),
          run(WheelControlMode::feedforward_only, StepKind::angular, kTurnRate)};
}

std::vector<RobotMetrics> robot_metrics(const SimResult& result) {
  std::vector<RobotMetrics> robots;
  for (const RobotTrace& trace : result.robots) {
    RobotMetrics metrics;
    metrics.name = trace.name;
    Accumulator position, heading, estimate, v, omega, uwb;
    for (std::size_t k = 0; k < trace.truth.size(); ++k) {
      const ReferenceState& ref = trace.reference[k];
      position.add(distance(trace.truth[k], ref));
      heading.add(wrap_angle(trace.truth[k].heading - ref.heading));
      estimate.add(distance(trace.estimate[k], trace.truth[k]));
      v.add(trace.v[k] - ref.v);
      omega.add(trace.omega[k] - ref.omega);
    }
    for (const FixSample& fix : trace.fixes) {
      ++metrics.fixes;
      if (fix.status != UwbStatus::ok) {
        ++metrics.failed_fixes;
        continue;
      }
      uwb.add((fix.position - fix.truth).norm());
    }
    metrics.position_rmse_m = position.rms();
    metrics.position_max_m = position.max;
    metrics.heading_rmse_rad = heading.rms();
    metrics.estimate_rmse_m = estimate.rms();
    metrics.estimate_max_m = estimate.max;
    metrics.v_rmse_mps = v.rms();
    metrics.omega_rmse_radps = omega.rms();
    metrics.uwb_rmse_m = uwb.rms();
    metrics.uwb_max_m = uwb.max;
    robots.push_back(metrics);
  }
  return robots;
}

FormationMetrics formation_metrics(const Plan& plan, const SimResult& result) {
  FormationMetrics formation;
  Accumulator all_pairs;
  for (const auto& [a, b] : formation_pairs(plan)) {
    const RobotTrace& ta = result.robots[a];
    const RobotTrace& tb = result.robots[b];
    Accumulator pair;
    for (std::size_t k = 0; k < result.times.size(); ++k) {
      const double error = distance(ta.truth[k], tb.truth[k]) - distance(ta.reference[k], tb.reference[k]);
      pair.add(error);
      all_pairs.add(error);
    }
    formation.pairs.push_back({ta.name, tb.name, distance(ta.reference.front(), tb.reference.front()), pair.rms(), pair.max});
  }
  formation.rms_error_m = all_pairs.rms();
  return formation;
}

std::vector<FaultRecovery> fault_recoveries(const Scenario& scenario, const Plan& plan, const SimResult& result) {
  std::vector<FaultRecovery> recoveries;
  const FaultParams& faults = scenario.faults;
  for (const PushFault& push : faults.pushes) {
    // Scenario validation names only robots of the formation.
    const std::size_t robot = plan.index_of(push.robot).value();
    const std::vector<double> error = tracking_error(result.robots[robot]);
    FaultRecovery recovery{"push", push.robot + " pushed by (" + std::to_string(push.displacement.x()) + ", " +
                                       std::to_string(push.displacement.y()) + ") m",
                           push.time, std::nullopt, 0.0};
    for (std::size_t k = 0; k < error.size(); ++k) {
      if (result.times[k] > push.time) recovery.peak_error_m = std::max(recovery.peak_error_m, error[k]);
    }
    if (const auto at = recovered_at(result.times, error, push.time + scenario.sim.dt,
                                     faults.recovery_tolerance, faults.recovery_hold)) {
      recovery.recovery_time_s = *at - push.time;
    }
    recoveries.push_back(recovery);
  }
  // Localization faults disturb everyone: the worst robot's tracking error, against the larger of the
  // tolerance and 1.5 × its RMS in the 5 s before the fault (UWB noise alone may exceed the tolerance).
  std::vector<double> worst(result.times.size(), 0.0);
  for (const RobotTrace& trace : result.robots) {
    const std::vector<double> error = tracking_error(trace);
    for (std::size_t k = 0; k < worst.size(); ++k) worst[k] = std::max(worst[k], error[k]);
  }
  const auto localization_fault = [&](std::string kind, std::string description, double start) {
    Accumulator before;
    for (std::size_t k = 0; k < worst.size(); ++k) {
      if (result.times[k] >= start - 5.0 && result.times[k] < start) before.add(worst[k]);
    }
    FaultRecovery recovery{std::move(kind), std::move(description), start, std::nullopt, 0.0};
    for (std::size_t k = 0; k < worst.size(); ++k) {
      if (result.times[k] >= start) recovery.peak_error_m = std::max(recovery.peak_error_m, worst[k]);
    }
    const double tolerance = std::max(faults.recovery_tolerance, 1.5 * before.rms());
    if (const auto at = recovered_at(result.times, worst, start, tolerance, faults.recovery_hold)) {
      recovery.recovery_time_s = *at - start;
    }
    recoveries.push_back(recovery);
  };
  for (const AnchorFailure& failure : faults.anchor_failures) {
    localization_fault("anchor_failure", "anchor " + std::to_string(failure.anchor) + " fails", failure.time);
  }
  for (const OutlierBurst& burst : faults.outliers) {
    localization_fault("outliers", "range outliers with probability " + std::to_string(burst.probability) + " until t = " +
                                       std::to_string(burst.end) + " s",
                       burst.start);
  }
  return recoveries;
}

RunSummary summarize(const Scenario& scenario, const Plan& plan, const SimResult& result) {
  RunSummary summary;
  summary.duration_s = result.times.empty() ? 0.0 : result.times.back();
  summary.robots = robot_metrics(result);
  FormationMetrics formation = formation_metrics(plan, result);
  summary.pairs = std::move(formation.pairs);
  summary.formation_rms_error_m = formation.rms_error_m;
  summary.faults = fault_recoveries(scenario, plan, result);
  summary.steps = wheel_step_responses(scenario);
  return summary;
}

}  // namespace formation
