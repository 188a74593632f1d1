#pragma once
// The measured quality of a run (the paper's Fig. 7, 8, 10–15): tracking, localization, formation
// distances, velocity errors, wheel step responses and fault recovery.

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

/// Two robots closer than a limit in a run, from when they came closer until they parted again.
struct ProximityEvent {
  std::string a;
  std::string b;
  double time_s{0.0};          ///< when they came closer than the limit
  double closest_m{0.0};       ///< their least distance until they parted (or the run ended)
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

struct RunSummary {
  double duration_s{0.0};
  std::vector<RobotMetrics> robots;
  std::vector<PairMetrics> pairs;
  double formation_rms_error_m{0.0};  ///< RMS over all pairs and times
  std::vector<FaultRecovery> faults;
  ProximityEvents near_misses;  ///< true positions closer than robot.min_separation
  ProximityEvents collisions;   ///< true positions closer than 2·robot.radius
  StepResponseSet step_responses;  ///< of the wheel drivers (summary.json's step_responses)
};

/// The pairs whose distance is reported: every pair of a formation of up to 20 robots; in a larger one
/// the formation's edges, each follower with its parent and each robot with its nearest neighbours at
/// the start (all those as near as the nearest), so that their number grows linearly.
[[nodiscard]] std::vector<std::pair<std::size_t, std::size_t>> formation_pairs(const Plan& plan);

/// How far two robots' true distance is from their planned distance at the same step (Fig. 8):
/// |p_a − p_b| − |r_a − r_b|. The one definition of a pair's error, for the summary and the report.
[[nodiscard]] double pair_distance_error(const RobotSample& a, const RobotSample& b);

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
    void add(double error);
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
  StepResponseSet step_responses_;  ///< they depend on the scenario's drive alone, not on the run
};

/// Everything above for a recorded run (replayed through RunMetrics).
[[nodiscard]] RunSummary summarize(const Scenario& scenario, const Plan& plan, const SimResult& result);

}  // namespace formation
