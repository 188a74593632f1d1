#include "formation/sim/run_summary.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "formation/core/angles.hpp"
#include "formation/core/proximity.hpp"

namespace formation {

namespace {

// The metrics' distances are between positions a run can reach: within kCoordinate (±10⁶ m) plus what the
// speed limits let it travel, so the squares stay far from overflow, and an underflow loses only distances
// below 1e-154 m. The square root of the sum is then std::hypot's value to an ulp, without its scaling.
double length(double dx, double dy) { return std::sqrt(dx * dx + dy * dy); }
double distance(const Pose2& a, const Pose2& b) { return length(a.x - b.x, a.y - b.y); }
double distance(const ReferenceState& a, const ReferenceState& b) { return length(a.x - b.x, a.y - b.y); }
double distance(const Pose2& a, const ReferenceState& b) { return length(a.x - b.x, a.y - b.y); }

constexpr std::size_t kAllPairsUpTo = 20;  // robots: beyond, only the formation's edges

}  // namespace

std::vector<std::pair<std::size_t, std::size_t>> formation_pairs(const Plan& plan) {
  const std::size_t n = plan.robots.size();
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  if (n <= kAllPairsUpTo) {
    for (std::size_t a = 0; a < n; ++a) {
      for (std::size_t b = a + 1; b < n; ++b) pairs.emplace_back(a, b);
    }
    return pairs;
  }
  for (std::size_t i = 1; i < n; ++i) pairs.emplace_back(*plan.parent_of(i), i);
  PlanSampler sampler(plan);
  std::vector<Eigen::Vector2d> start;
  for (const ReferenceState& state : sampler.at(0.0)) start.emplace_back(state.x, state.y);
  // Each robot's nearest distance, from the pairs within a little more than the closest of all; a robot
  // with no pair that near (set apart from the rest) is measured against every other.
  constexpr double kTies = 1.0 + 1e-9;  // neighbours as near as the nearest, up to rounding
  const double closest = min_pair_distance(start);
  const std::vector<PointPair> near = pairs_within(start, std::max(2.0 * closest, 1e-9));
  std::vector<double> nearest(n, std::numeric_limits<double>::infinity());
  for (const PointPair& pair : near) {
    nearest[pair.a] = std::min(nearest[pair.a], pair.distance);
    nearest[pair.b] = std::min(nearest[pair.b], pair.distance);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isfinite(nearest[i])) continue;
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const double d = std::hypot(start[i].x() - start[j].x(), start[i].y() - start[j].y());
      if (d < nearest[i]) nearest[i] = d;
    }
    for (std::size_t j = 0; j < n; ++j) {
      const double d = std::hypot(start[i].x() - start[j].x(), start[i].y() - start[j].y());
      if (j != i && d <= nearest[i] * kTies) pairs.emplace_back(std::min(i, j), std::max(i, j));
    }
  }
  for (const PointPair& pair : near) {
    if (pair.distance <= nearest[pair.a] * kTies || pair.distance <= nearest[pair.b] * kTies)
      pairs.emplace_back(pair.a, pair.b);
  }
  for (auto& [a, b] : pairs) {
    if (a > b) std::swap(a, b);
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  return pairs;
}

RunPairs run_pairs(const Scenario& scenario, const Plan& plan, std::size_t stop_at) {
  std::vector<Eigen::Vector2d> start;
  for (const Pose2& pose : initial_poses(plan)) start.emplace_back(pose.x, pose.y);
  const std::size_t n = start.size();
  RunPairs pairs;
  const double limit = std::max(scenario.robot.min_separation, 2.0 * scenario.robot.radius);
  pairs.proximity = count_pairs_within(start, limit + kProximityMargin, stop_at);
  if (n <= kAllPairsUpTo) {
    pairs.formation = n * (n - 1) / 2;
  } else {
    // formation_pairs' edges and its pairs as near as twice the nearest, which robots on top of each other
    // make every pair of them.
    const double closest = min_pair_distance(start);
    pairs.formation = (n - 1) + count_pairs_within(start, std::max(2.0 * closest, 1e-9), stop_at);
  }
  return pairs;
}

StepResponseSet wheel_step_responses(const Scenario& scenario) {
  const DriveParams simulated = scenario.motor.simulated_drive(scenario.robot.wheel_base);
  const double dt = scenario.sim.dt;
  constexpr double kDuration = 3.0;  // s: several closed-loop time constants
  constexpr double kTurnRate = 0.5;  // rad/s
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

double RunMetrics::Accumulator::rms() const {
  return count ? std::sqrt(sum_squares / static_cast<double>(count)) : 0.0;
}

void RunMetrics::RecoveryWatch::add(double t, double error, double hold) {
  if (recovered || t < from) return;
  if (error > tolerance) {
    candidate.reset();
  } else if (!candidate) {
    candidate = t;
  }
  if (candidate && t - *candidate >= hold) recovered = candidate;
}

void RunMetrics::ProximityWatch::add(std::size_t k, double t, const PointPair& pair,
                                     const std::vector<std::string>& names) {
  if (!(pair.distance < events.limit_m)) return;
  const auto [found, began] = open.try_emplace({pair.a, pair.b}, Open{kMaxProximityEvents, k});
  found->second.seen = k;
  if (began) {
    ++events.count;
    if (events.events.size() < kMaxProximityEvents) {
      found->second.event = events.events.size();
      events.events.push_back({names[pair.a], names[pair.b], t, pair.distance, t});
    }
    return;
  }
  if (found->second.event == kMaxProximityEvents) return;
  ProximityEvent& event = events.events[found->second.event];
  if (pair.distance < event.closest_m) {
    event.closest_m = pair.distance;
    event.closest_time_s = t;
  }
}

void RunMetrics::ProximityWatch::close_unseen(std::size_t k) {
  std::erase_if(open, [k](const auto& entry) { return entry.second.seen != k; });
}

RunMetrics::RunMetrics(const Scenario& scenario, const Plan& plan)
    : scenario_(scenario),
      plan_(plan),
      robots_(plan.robots.size()),
      neighbors_(kProximityMargin),
      positions_(plan.robots.size()),
      step_responses_(wheel_step_responses(scenario)),
      holds_(plan.robots.size()),
      open_deadlock_(plan.robots.size()),
      tracking_(plan.robots.size()),
      held_(plan.robots.size()) {
  for (const RobotPlan& robot : plan.robots) names_.push_back(robot.name);
  near_misses_.events.limit_m = scenario.robot.min_separation;
  collisions_.events.limit_m = 2.0 * scenario.robot.radius;
  if (plan.obstacles) {
    clearances_.assign(plan.robots.size(), ClearanceWatch(scenario.robot.radius));
    obstacle_contact_.assign(plan.robots.size(), 0);
    obstacle_collisions_.limit_m = scenario.robot.radius;
  }
  for (const auto& [a, b] : formation_pairs(plan)) pairs_.push_back({a, b, std::nullopt, {}});
  pair_errors_.resize(pairs_.size());
  if (plan.obstacles) clear_.resize(plan.robots.size());
  safety_parts_.resize(robot_parts());
  const FaultParams& faults = scenario.faults;
  for (const PushFault& push : faults.pushes) {
    FaultWatch fault;
    fault.recovery = {"push",
                      push.robot + " pushed by (" + std::to_string(push.displacement.x()) + ", " +
                          std::to_string(push.displacement.y()) + ") m",
                      push.time, std::nullopt, 0.0};
    fault.robot = plan.index_of(push.robot).value();  // scenario validation names only robots of the formation
    fault.watch = {push.time + scenario.sim.dt, faults.recovery_tolerance, std::nullopt, std::nullopt};
    fault.started = true;
    faults_.push_back(fault);
  }
  // Localization faults disturb everyone: the worst robot's tracking error, against the larger of the
  // tolerance and 1.5 × its RMS in the 5 s before the fault (UWB noise alone may exceed the tolerance).
  const auto localization_fault = [&](std::string kind, std::string description, double start) {
    FaultWatch fault;
    fault.recovery = {std::move(kind), std::move(description), start, std::nullopt, 0.0};
    fault.watch.from = start;
    faults_.push_back(fault);
  };
  for (const AnchorFailure& failure : faults.anchor_failures) {
    localization_fault("anchor_failure", "anchor " + std::to_string(failure.anchor) + " fails", failure.time);
  }
  for (const OutlierBurst& burst : faults.outliers) {
    localization_fault("outliers",
                       "range outliers with probability " + std::to_string(burst.probability) +
                           " until t = " + std::to_string(burst.end) + " s",
                       burst.start);
  }
}

void RunMetrics::on_fix(std::size_t robot, const FixSample& fix) {
  RobotErrors& errors = robots_[robot];
  ++errors.fixes;
  if (fix.status != UwbStatus::ok) {
    ++errors.failed_fixes;
    return;
  }
  errors.uwb.add((fix.position - fix.truth).norm());
}

std::size_t RunMetrics::robot_parts() const noexcept {
  return (robots_.size() + kRobotsPerPart - 1) / kRobotsPerPart;
}

std::size_t RunMetrics::step_parts(std::size_t k, double t, const std::vector<RobotSample>& robots) {
  parted_ = k;
  parted_t_ = t;
  step_ = &robots;
  return robot_parts() + (pairs_.size() + kPairsPerPart - 1) / kPairsPerPart;
}

void RunMetrics::on_step_part(std::size_t part) {
  const std::size_t robot_parts = this->robot_parts();
  if (part < robot_parts) {
    robots_part(part * kRobotsPerPart, std::min(robots_.size(), (part + 1) * kRobotsPerPart));
  } else {
    const std::size_t begin = (part - robot_parts) * kPairsPerPart;
    pairs_part(begin, std::min(pairs_.size(), begin + kPairsPerPart));
  }
}

// Robots [begin, end) of the step: their own errors, and what the serial rest of on_step reads of them.
void RunMetrics::robots_part(std::size_t begin, std::size_t end) {
  const std::vector<RobotSample>& robots = *step_;
  SafetyCounts& safety = safety_parts_[begin / kRobotsPerPart];
  safety = {};
  for (std::size_t i = begin; i < end; ++i) {
    const RobotSample& step = robots[i];
    positions_[i] = {step.truth.x, step.truth.y};
    RobotErrors& errors = robots_[i];
    const double tracking = distance(step.truth, step.reference);
    errors.position.add(tracking);
    errors.heading.add(wrap_angle(step.truth.heading - step.reference.heading));
    errors.estimate.add(distance(step.estimate, step.truth));
    errors.v.add(step.v - step.reference.v);
    errors.omega.add(step.omega - step.reference.omega);
    tracking_[i] = tracking;
    if (!clear_.empty()) clear_[i] = clearances_[i].add(*plan_.obstacles, parted_t_, positions_[i]);
    if (step.safety != SafetyAction::none) {
      ++safety.interventions;
      safety.blocked += step.safety == SafetyAction::blocked;
      safety.max_dv = std::max(safety.max_dv, std::abs(step.safety_change.v));
      safety.max_domega = std::max(safety.max_domega, std::abs(step.safety_change.omega));
    }
    // A hold clock that is not running starts only on a filtered step: the others leave it as it is.
    held_[i] = step.safety != SafetyAction::none || holds_[i].since.has_value();
  }
}

void RunMetrics::pairs_part(std::size_t begin, std::size_t end) {
  const std::vector<RobotSample>& robots = *step_;
  for (std::size_t p = begin; p < end; ++p) {
    PairErrors& pair = pairs_[p];
    const RobotSample& a = robots[pair.a];
    const RobotSample& b = robots[pair.b];
    if (!pair.desired) pair.desired = distance(a.reference, b.reference);
    const double error = pair_distance_error(a, b);
    pair.error.add(error);
    pair_errors_[p] = error;
  }
}

void RunMetrics::watch_safety(double t, const std::vector<RobotSample>& robots) {
  for (const PointPair& pair : close_pairs_) {
    if (pair.distance <= near_misses_.events.limit_m) {
      safety_.min_distance_m = std::min(safety_.min_distance_m.value_or(pair.distance), pair.distance);
    }
  }
  robot_steps_ += robots.size();
  for (const SafetyCounts& part : safety_parts_) {
    safety_.interventions += part.interventions;
    safety_.blocked += part.blocked;
    safety_.max_dv_mps = std::max(safety_.max_dv_mps, part.max_dv);
    safety_.max_domega_radps = std::max(safety_.max_domega_radps, part.max_domega);
  }
  for (std::size_t i = 0; i < robots.size(); ++i) {
    if (!held_[i]) continue;
    // Held as the agents judge it (RobotAgent, HoldClock), on the true pose.
    const RobotSample& s = robots[i];
    const double error = std::hypot(s.truth.x - s.reference.x, s.truth.y - s.reference.y);
    HoldClock& hold = holds_[i];
    const std::optional<double> before = hold.since;
    hold.update(t, s.safety != SafetyAction::none, error, scenario_.safety.deadlock_time);
    if (hold.since != before) {
      // Not held any more (the deadlock ends now), or held afresh after progress (it ended before).
      if (open_deadlock_[i] && !hold.since && *open_deadlock_[i] < safety_.deadlocks.size()) {
        safety_.deadlocks[*open_deadlock_[i]].end_s = t;
      }
      open_deadlock_[i].reset();
      continue;
    }
    if (!hold.since) continue;
    if (open_deadlock_[i]) {
      if (*open_deadlock_[i] < safety_.deadlocks.size()) safety_.deadlocks[*open_deadlock_[i]].end_s = t;
    } else if (t - *hold.since >= scenario_.safety.deadlock_time) {
      ++safety_.deadlock_count;
      open_deadlock_[i] =
          safety_.deadlocks.size() < kMaxProximityEvents ? safety_.deadlocks.size() : kMaxProximityEvents;
      if (safety_.deadlocks.size() < kMaxProximityEvents) safety_.deadlocks.push_back({names_[i], *hold.since, t});
    }
  }
}

void RunMetrics::on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) {
  // Unparted (a replay, or a caller that shares no work): the parts here, in order.
  if (parted_ != k || step_ != &robots) {
    const std::size_t parts = step_parts(k, t, robots);
    for (std::size_t part = 0; part < parts; ++part) on_step_part(part);
  }
  parted_.reset();
  duration_ = t;
  neighbors_.within(positions_, std::max(near_misses_.events.limit_m, collisions_.events.limit_m), close_pairs_);
  for (const PointPair& pair : close_pairs_) {
    near_misses_.add(k, t, pair, names_);
    collisions_.add(k, t, pair, names_);
  }
  near_misses_.close_unseen(k);
  collisions_.close_unseen(k);
  for (std::size_t i = 0; i < clear_.size(); ++i) {
    const std::optional<ObstacleDistance>& d = clear_[i];
    const bool touching = d && d->distance < obstacle_collisions_.limit_m;
    std::size_t& open = obstacle_contact_[i];
    if (!touching) {
      open = 0;
      continue;
    }
    // One event from when a footprint first touches an obstacle until it is clear of every one again.
    if (open == 0) {
      ++obstacle_collisions_.count;
      if (obstacle_collisions_.events.size() < kMaxProximityEvents) {
        obstacle_collisions_.events.push_back({names_[i], plan_.obstacles->label(d->obstacle), t, d->distance, t});
      }
      open = obstacle_collisions_.count;
    }
    if (open <= obstacle_collisions_.events.size()) {
      ProximityEvent& event = obstacle_collisions_.events[open - 1];
      if (d->distance < event.closest_m) {
        event.b = plan_.obstacles->label(d->obstacle);
        event.closest_m = d->distance;
        event.closest_time_s = t;
      }
    }
  }
  watch_safety(t, robots);
  const double worst = robots.empty() ? 0.0 : std::max(0.0, *std::max_element(tracking_.begin(), tracking_.end()));
  // In pair order, as the pairs were listed: the sum's bits do not depend on how the parts ran.
  for (const double error : pair_errors_) all_pairs_.add(error);
  const FaultParams& faults = scenario_.faults;
  for (FaultWatch& fault : faults_) {
    const double start = fault.recovery.time_s;
    const double error = fault.robot ? distance(robots[*fault.robot].truth, robots[*fault.robot].reference) : worst;
    if (fault.robot) {
      if (t > start) fault.recovery.peak_error_m = std::max(fault.recovery.peak_error_m, error);
    } else if (t < start) {
      if (t >= start - 5.0) fault.before.add(error);
      continue;
    } else {
      if (!fault.started) fault.watch.tolerance = std::max(faults.recovery_tolerance, 1.5 * fault.before.rms());
      fault.started = true;
      fault.recovery.peak_error_m = std::max(fault.recovery.peak_error_m, error);
    }
    fault.watch.add(t, error, faults.recovery_hold);
  }
}

RunSummary RunMetrics::summary() const {
  RunSummary summary;
  summary.duration_s = duration_;
  for (std::size_t i = 0; i < robots_.size(); ++i) {
    const RobotErrors& errors = robots_[i];
    RobotMetrics metrics;
    metrics.name = plan_.robots[i].name;
    metrics.position_rmse_m = errors.position.rms();
    metrics.position_max_m = errors.position.max;
    metrics.heading_rmse_rad = errors.heading.rms();
    metrics.estimate_rmse_m = errors.estimate.rms();
    metrics.estimate_max_m = errors.estimate.max;
    metrics.v_rmse_mps = errors.v.rms();
    metrics.omega_rmse_radps = errors.omega.rms();
    metrics.uwb_rmse_m = errors.uwb.rms();
    metrics.uwb_max_m = errors.uwb.max;
    metrics.fixes = errors.fixes;
    metrics.failed_fixes = errors.failed_fixes;
    summary.robots.push_back(metrics);
  }
  for (const PairErrors& pair : pairs_) {
    summary.pairs.push_back({plan_.robots[pair.a].name, plan_.robots[pair.b].name, pair.desired.value_or(0.0),
                             pair.error.rms(), pair.error.max});
  }
  summary.formation_rms_error_m = all_pairs_.rms();
  summary.safety = safety_;
  summary.safety.enabled = scenario_.safety.enabled;
  summary.safety.time_share =
      robot_steps_ > 0 ? static_cast<double>(safety_.interventions) / static_cast<double>(robot_steps_) : 0.0;
  for (const FaultWatch& fault : faults_) {
    FaultRecovery recovery = fault.recovery;
    if (fault.watch.recovered) recovery.recovery_time_s = *fault.watch.recovered - recovery.time_s;
    summary.faults.push_back(recovery);
  }
  summary.near_misses = near_misses_.events;
  summary.collisions = collisions_.events;
  summary.step_responses = step_responses_;
  if (plan_.obstacles) {
    ObstacleSummary obstacles;
    obstacles.collisions = obstacle_collisions_;
    obstacles.distance_m = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < clearances_.size(); ++i) {
      const std::optional<ClearanceWatch::Record>& least = clearances_[i].least();
      if (!least || !(least->nearest.distance < obstacles.distance_m)) continue;
      obstacles.robot = names_[i];
      obstacles.to = plan_.obstacles->label(least->nearest.obstacle);
      obstacles.time_s = least->time_s;
      obstacles.position = least->position;
      obstacles.distance_m = least->nearest.distance;
      obstacles.clearance_m = least->nearest.distance - scenario_.robot.radius;
    }
    summary.obstacles = obstacles;
  }
  return summary;
}

RunSummary summarize(const Scenario& scenario, const Plan& plan, const SimResult& result) {
  RunMetrics metrics(scenario, plan);
  replay(result, metrics);
  return metrics.summary();
}

}  // namespace formation
