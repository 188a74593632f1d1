#pragma once
// The measured quality of a run (the paper's Fig. 7, 8, 10–15): tracking, localization, formation
// distances, velocity errors, wheel step responses and fault recovery.

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "formation/core/proximity.hpp"
#include "formation/drive/step_response.hpp"
#include "formation/sim/run_observer.hpp"
#include "formation/sim/simulator.hpp"

namespace formation {

struct RobotMetrics {
  std::string name;
  double position_rmse_m{0.0};  ///< true position against the plan's reference
  double position_max_m{0.0};
  double heading_rmse_rad{0.0};
  double uwb_rmse_m{0.0};  ///< UWB fixes against the true position (Fig. 7)
  double uwb_max_m{0.0};
  double estimate_rmse_m{0.0};  ///< fused estimate against the true position
  double estimate_max_m{0.0};
  double v_rmse_mps{0.0};  ///< true v against the reference (Fig. 10–11)
  double omega_rmse_radps{0.0};
  std::size_t fixes{0};
  std::size_t failed_fixes{0};  ///< fixes whose status was not ok
};

struct PairMetrics {
  std::string a;
  std::string b;
  double desired_m{0.0};    ///< the planned distance at t = 0 (constant in a rigid formation)
  double rms_error_m{0.0};  ///< of |p_a − p_b| against the planned distance at each time (Fig. 8)
  double max_error_m{0.0};
};

struct FaultRecovery {
  std::string kind;  ///< push, anchor_failure, outliers
  std::string description;
  double time_s{0.0};
  std::optional<double> recovery_time_s;  ///< empty when the run ended before it recovered
  double peak_error_m{0.0};
};

/// Two robots closer than a limit in a run, from when they came closer until they parted again.
struct ProximityEvent {
  std::string a;
  std::string b;
  double time_s{0.0};     ///< when they came closer than the limit
  double closest_m{0.0};  ///< their least distance until they parted (or the run ended)
  double closest_time_s{0.0};
};

/// Every pair that came closer than a limit: how often, and the first kMaxProximityEvents in full.
struct ProximityEvents {
  double limit_m{0.0};
  std::size_t count{0};
  std::vector<ProximityEvent> events;  ///< in the order they began
};

/// Events kept in full per kind; beyond, they are only counted.
inline constexpr std::size_t kMaxProximityEvents = 1000;

struct StepResponseSet {
  StepResponse linear_pid;
  StepResponse linear_feedforward;
  StepResponse angular_pid;
  StepResponse angular_feedforward;
};

/// The robots' true positions against the obstacles and the arena, in a scenario that has them.
struct ObstacleSummary {
  ProximityEvents collisions;  ///< a robot (a) closer than robot.radius to an obstacle (b): its footprint touches it
  std::string robot;           ///< the robot that came nearest an obstacle or the arena's wall
  std::string to;
  double time_s{0.0};
  Eigen::Vector2d position{Eigen::Vector2d::Zero()};
  double distance_m{0.0};   ///< signed, from its centre (negative inside)
  double clearance_m{0.0};  ///< distance_m − robot.radius
};

/// A robot held still by its safety filter while far from its reference, for safety.deadlock_time or longer.
struct Deadlock {
  std::string robot;
  double start_s{0.0};
  double end_s{0.0};  ///< when it moved on again (or the run ended)
};

/// What the safety filters did over the run, and how close the robots came (true positions).
struct SafetySummary {
  bool enabled{false};
  std::size_t interventions{0};          ///< robot-steps whose command the filter changed
  std::size_t blocked{0};                ///< of them, braked to a stop: no command kept every constraint
  double time_share{0.0};                ///< interventions over all robot-steps
  double max_dv_mps{0.0};                ///< the largest change of v
  double max_domega_radps{0.0};          ///< the largest change of ω
  std::optional<double> min_distance_m;  ///< the least distance of two robots, when within robot.min_separation
  std::size_t deadlock_count{0};
  std::vector<Deadlock> deadlocks;  ///< the first kMaxProximityEvents
};

struct RunSummary {
  double duration_s{0.0};
  std::vector<RobotMetrics> robots;
  std::vector<PairMetrics> pairs;
  double formation_rms_error_m{0.0};  ///< RMS over all pairs and times
  std::vector<FaultRecovery> faults;
  ProximityEvents near_misses;               ///< true positions closer than robot.min_separation
  ProximityEvents collisions;                ///< true positions closer than 2·robot.radius
  StepResponseSet step_responses;            ///< of the wheel drivers (summary.json's step_responses)
  std::optional<ObstacleSummary> obstacles;  ///< with obstacles or an arena only
  SafetySummary safety;
};

/// The pairs whose distance is reported: every pair of a formation of up to 20 robots; in a larger one
/// the formation's edges, each follower with its parent and each robot with its nearest neighbours at
/// the start (all those as near as the nearest), so that their number grows linearly.
[[nodiscard]] std::vector<std::pair<std::size_t, std::size_t>> formation_pairs(const Plan& plan);

/// The margin of RunMetrics' neighbour list: robots move a few centimetres per step, so it is rebuilt every
/// few seconds.
inline constexpr double kProximityMargin = 0.5;  // m

/// Run work units (robot-steps) per pair RunMetrics checks in a step (docs/design.md, "The cost model").
inline constexpr double kPairCheckUnits = 0.1;

/// The most pairs RunMetrics may check in a step: each close one is an open event in memory (about 100 B),
/// and a million pairs of overlapping robots is a mistake, not a formation.
inline constexpr std::size_t kMaxRunPairs = 1000000;

/// The pairs RunMetrics checks every step, counted from the plan's start before the run: the candidates of
/// its near-miss and collision list (within max(robot.min_separation, 2·robot.radius) + kProximityMargin)
/// and the formation_pairs. Each count stops at `stop_at`, so that pairs beyond any budget are not listed.
struct RunPairs {
  std::size_t proximity{0};
  std::size_t formation{0};
};
[[nodiscard]] RunPairs run_pairs(const Scenario& scenario, const Plan& plan,
                                 std::size_t stop_at = static_cast<std::size_t>(-1));

/// How far two robots' true distance is from their planned distance at the same step (Fig. 8):
/// |p_a − p_b| − |r_a − r_b|. The one definition of a pair's error, for the summary and the report.
/// Inline: a run takes one per formation pair at every step. Each distance is the square root of the summed
/// squares (positions a run reaches keep them far from overflow), std::hypot's value to an ulp.
[[nodiscard]] inline double pair_distance_error(const RobotSample& a, const RobotSample& b) {
  const double tx = a.truth.x - b.truth.x;
  const double ty = a.truth.y - b.truth.y;
  const double rx = a.reference.x - b.reference.x;
  const double ry = a.reference.y - b.reference.y;
  return std::sqrt(tx * tx + ty * ty) - std::sqrt(rx * rx + ry * ry);
}

/// Linear and angular velocity steps of the scenario's simulated drive with and without PID (Fig. 12–15):
/// a step to leader.max_speed and to the same speed over a 2 m radius as a turn rate.
[[nodiscard]] StepResponseSet wheel_step_responses(const Scenario& scenario);

/// The summary's metrics accumulated as the run happens: each robot's tracking, localization and velocity
/// errors, the distance errors of the formation_pairs and how long each fault took to recover from, in
/// memory that grows with the robots and the pairs, not with the duration.
class RunMetrics final : public RunObserver {
 public:
  /// Both must outlive it. Simulates the wheel step responses of the scenario's drive once, here.
  RunMetrics(const Scenario& scenario, const Plan& plan);
  RunMetrics(Scenario&&, const Plan&) = delete;
  RunMetrics(const Scenario&, Plan&&) = delete;

  void on_fix(std::size_t robot, const FixSample& fix) override;
  void on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) override;
  /// Each robot's errors, kRobotsPerPart robots a part, and the formation pairs' distances, kPairsPerPart
  /// pairs a part: what on_step adds up in robot and pair order, the same bits however many threads ran them.
  std::size_t step_parts(std::size_t k, double t, const std::vector<RobotSample>& robots) override;
  void on_step_part(std::size_t part) override;

  static constexpr std::size_t kRobotsPerPart = 64;
  static constexpr std::size_t kPairsPerPart = 128;

  /// The metrics of the steps so far and the wheel step responses of the scenario's drive.
  [[nodiscard]] RunSummary summary() const;

 private:
  // The first time at or after `from` when an error stays within `tolerance` for `hold` seconds.
  struct RecoveryWatch {
    double from{0.0};
    double tolerance{0.0};
    std::optional<double> candidate;
    std::optional<double> recovered;
    void add(double t, double error, double hold);
  };
  struct Accumulator {
    double sum_squares{0.0};
    double max{0.0};
    std::size_t count{0};
    // Inline: a run adds six per robot and one or two per pair at every step.
    void add(double error) {
      sum_squares += error * error;
      max = std::max(max, std::abs(error));
      ++count;
    }
    [[nodiscard]] double rms() const;
  };
  struct RobotErrors {
    Accumulator position, heading, estimate, v, omega, uwb;
    std::size_t fixes{0};
    std::size_t failed_fixes{0};
  };
  struct PairErrors {
    std::size_t a{0};
    std::size_t b{0};
    std::optional<double> desired;
    Accumulator error;
  };
  // The pairs closer than one limit that are still close, and the events so far.
  struct ProximityWatch {
    struct Open {
      std::size_t event{0};  ///< index in events.events, or kMaxProximityEvents when not kept
      std::size_t seen{0};   ///< the last step it was close
    };
    ProximityEvents events;
    std::map<std::pair<std::size_t, std::size_t>, Open> open;
    void add(std::size_t k, double t, const PointPair& pair, const std::vector<std::string>& names);
    void close_unseen(std::size_t k);
  };
  struct FaultWatch {
    FaultRecovery recovery;
    std::optional<std::size_t> robot;  ///< the pushed robot; none for a localization fault (the worst robot)
    Accumulator before;                ///< the worst error in the 5 s before a localization fault
    RecoveryWatch watch;
    bool started{false};
  };

  // What a part of robots found of the safety filters (counts and maxima: the same in any order of parts).
  struct SafetyCounts {
    std::size_t interventions{0};
    std::size_t blocked{0};
    double max_dv{0.0};
    double max_domega{0.0};
  };

  void robots_part(std::size_t begin, std::size_t end);
  void pairs_part(std::size_t begin, std::size_t end);
  [[nodiscard]] std::size_t robot_parts() const noexcept;
  void watch_safety(double t, const std::vector<RobotSample>& robots);

  const Scenario& scenario_;
  const Plan& plan_;
  double duration_{0.0};
  std::vector<RobotErrors> robots_;
  std::vector<PairErrors> pairs_;
  Accumulator all_pairs_;
  std::vector<FaultWatch> faults_;
  std::vector<std::string> names_;
  NeighborPairs neighbors_;
  std::vector<Eigen::Vector2d> positions_;
  std::vector<PointPair> close_pairs_;
  ProximityWatch near_misses_;
  ProximityWatch collisions_;
  std::vector<ClearanceWatch> clearances_;     ///< per robot, when the plan has obstacles or an arena
  std::vector<std::size_t> obstacle_contact_;  ///< per robot: the open collision's event + 1, or 0
  ProximityEvents obstacle_collisions_;
  StepResponseSet step_responses_;  ///< they depend on the scenario's drive alone, not on the run
  SafetySummary safety_;
  std::size_t robot_steps_{0};
  std::vector<HoldClock> holds_;  ///< per robot: how long its filter has held it (the agents' rule, on the truth)
  std::vector<std::optional<std::size_t>>
      open_deadlock_;  ///< per robot: its deadlock in safety_.deadlocks, while it lasts
  // The step being parted (step_parts) and what its parts found, for on_step.
  std::optional<std::size_t> parted_;
  double parted_t_{0.0};
  const std::vector<RobotSample>* step_{nullptr};
  std::vector<double> tracking_;                        ///< per robot: its distance from its reference
  std::vector<std::optional<ObstacleDistance>> clear_;  ///< per robot: ClearanceWatch::add's, with obstacles
  std::vector<unsigned char> held_;                     ///< per robot: its hold clock is to be updated
  std::vector<SafetyCounts> safety_parts_;              ///< per part of robots
  std::vector<double> pair_errors_;                     ///< per formation pair: its distance error
};

/// Everything above for a recorded run (replayed through RunMetrics).
[[nodiscard]] RunSummary summarize(const Scenario& scenario, const Plan& plan, const SimResult& result);

}  // namespace formation
