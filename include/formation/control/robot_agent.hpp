#pragma once
// The software on one robot: its pose estimate (UWB fixes fused with odometry, paper section 2.2) and
// its tracking controller. It sees only what a real robot sees: its wheel encoders, its UWB ranges and
// the state its parent broadcasts. The single-process simulator and the DDS nodes both run it.

#include <cstddef>
#include <deque>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "formation/control/agent_params.hpp"
#include "formation/control/agent_status.hpp"
#include "formation/control/frame_broadcast.hpp"
#include "formation/control/open_loop_follower.hpp"
#include "formation/control/reference_source.hpp"
#include "formation/localization/localizer.hpp"
#include "formation/localization/uwb.hpp"
#include "formation/planning/reshape.hpp"

namespace formation {

struct AgentOutput {
  VelocityCommand command;
  ReferenceState reference;  ///< what the robot tracks now (its on-line reference)
  AgentStatus status{AgentStatus::tracking};
  std::optional<Eigen::Vector2d> lookahead;  ///< m, the pursuit laws' look-ahead point when one was pursued
  SafetyAction safety{SafetyAction::none};   ///< what the safety filter did to the tracking law's command
  VelocityCommand safety_change;             ///< the filtered command minus the tracking law's
};

/// How a follower rode out gaps in its parent's broadcasts (extrapolate_over_gap): a gap begins when the
/// newest state is older than the gap horizon (parent_horizon) and ends with the next state or
/// with the failsafe (control.leader_timeout).
struct GapReport {
  std::size_t count{0};           ///< gaps begun
  double total_s{0.0};            ///< s of control steps within a gap
  double longest_s{0.0};          ///< s: the longest a state was carried beyond the horizon
  double max_uncertainty_m{0.0};  ///< m: the largest GapExtrapolation::uncertainty
};

class RobotAgent {
 public:
  /// The formation's leader when `parent_offset` is empty: it tracks `reference`. A follower builds its
  /// reference from its parent's broadcasts and its place `parent_offset` (m) in the parent's frame (over
  /// time, when the formation changes shape), and
  /// reads `reference` for its start and for the turn-rate rate it broadcasts. `reference` must outlive
  /// the agent. `initial_pose` is where the robot is placed (and knows it is).
  RobotAgent(const AgentParams& params, std::string name, const ReferenceSource& reference, const Pose2& initial_pose,
             std::optional<OffsetSchedule> parent_offset = std::nullopt);
  RobotAgent(const AgentParams&, std::string, ReferenceSource&&, const Pose2&,
             std::optional<OffsetSchedule> = std::nullopt) = delete;  // the reference would dangle
  /// The same with parameters shared by many agents (the simulator's: one copy read by every robot's step,
  /// which stays in cache, rather than one per robot streamed from memory). Throws std::invalid_argument
  /// when `params` is null.
  RobotAgent(std::shared_ptr<const AgentParams> params, std::string name, const ReferenceSource& reference,
             const Pose2& initial_pose, std::optional<OffsetSchedule> parent_offset = std::nullopt);
  RobotAgent(std::shared_ptr<const AgentParams>, std::string, ReferenceSource&&, const Pose2&,
             std::optional<OffsetSchedule> = std::nullopt) = delete;  // the reference would dangle

  /// Wheel encoders: predicts the pose estimate over dt (Localizer::on_odometry).
  void on_odometry(const WheelSpeeds& measured, double dt);
  /// on_odometry for many agents at once, agents[i] with measured[i]: their filters' predictions in one SIMD
  /// kernel (Localizer's array on_odometry), each agent ending as its own on_odometry leaves it, to the bit.
  /// The spans have one size (else std::invalid_argument).
  static void on_odometry(std::span<RobotAgent> agents, std::span<const WheelSpeeds> measured, double dt);
  /// UWB ranges, fused as ekf.update says (Localizer::on_ranges). Returns the status of their fix.
  UwbStatus on_ranges(std::span<const RangeMeasurement> ranges);
  /// on_ranges for many agents at once, agents[i] with ranges[i], statuses[i] its status: their fixes in one SIMD
  /// batch (Localizer's array on_ranges), each agent ending as its own on_ranges leaves it, to the bit. The spans
  /// have one size (else std::invalid_argument).
  static void on_ranges(std::span<RobotAgent> agents, std::span<const std::vector<RangeMeasurement>> ranges,
                        std::span<UwbStatus> statuses);
  /// A broadcast from this robot's parent. Returns false (and ignores it) when it is implausible.
  bool on_parent_state(const FrameBroadcast& state);

  /// A neighbour's broadcast (`id`: who sent it, any number unique among the robots). The newest per sender
  /// is kept, for at most kMaxSafetyNeighbors senders (a full table forgets the stalest); what it hears is
  /// what its safety filter keeps clear of. Allocates its table once, at the first call.
  void on_neighbor_state(std::size_t id, const NeighborState& state);
  /// This robot's broadcast for its neighbours' safety filters: its estimate, its speeds from its last
  /// encoder reading and σ.
  [[nodiscard]] NeighborState neighbor_state(double t) const noexcept;

  /// A follower's parent carried forward to time t, as act(t) reads it: its newest broadcast, extrapolated
  /// over `horizon` (parent_horizon) with `max_accel` (control.max_decel) beyond it.
  struct ParentMotion {
    FrameBroadcast state;
    double t{0.0};
    double horizon{0.0};
    double max_accel{0.0};
    GapExtrapolation carried;  ///< extrapolate_over_gap(state, t, horizon, max_accel)
  };
  /// What act(t) would carry its parent's state to t with; nothing before the first broadcast or for the leader.
  [[nodiscard]] std::optional<ParentMotion> parent_motion(double t) const;

  /// What the robot does at time t: its command, the reference it tracks and its status. Never throws.
  /// `sibling`, another follower's parent_motion(t) if not null, is used when it was made from the same broadcast (to the
  /// bit) with the same horizon and acceleration, so that a parent's followers extrapolate it once; otherwise
  /// the agent makes its own. Either way the output is the same.
  [[nodiscard]] AgentOutput act(double t, const ParentMotion* sibling = nullptr);

  /// act in two halves, for a caller that runs the Kanayama law over many robots at once (kanayama_controls):
  /// begin_act's output has the reference and the status, and its command unless `tracking` is set; then the
  /// caller sets output.command to kanayama_control(tracking->reference, tracking->estimate, control.gains)
  /// and finish_act(t, step) gives what act(t, sibling) gives, to the bit. Never throw.
  struct Tracking {
    ReferenceState reference;  ///< the on-line reference fed forward over the step (v + a·dt)
    Pose2 estimate;
  };
  struct Step {
    AgentOutput output;
    std::optional<Tracking> tracking;  ///< the law's input when the command is Kanayama's, still to be set
    bool finished{false};              ///< output is act's already (the failsafe's braking)
  };
  [[nodiscard]] Step begin_act(double t, const ParentMotion* sibling = nullptr);
  [[nodiscard]] AgentOutput finish_act(double t, const Step& step);

  /// This robot's broadcast for its own followers, made after act(t) (the simulator and the DDS node both
  /// broadcast the step they just acted on): the motion of its reference (v, ω, accel) and the plan's α,
  /// at a pose that is, for a follower whose act(t) tracked (AgentStatus::tracking), its reference's, the
  /// frame it steers to (at rest, with the heading its reference last moved with); for the leader, and for
  /// a follower without a reference of its own at t (waiting for its parent's first state, braking for its
  /// lost parent, or not acted at t), its estimate. A switch between the two moves the pose by the
  /// follower's distance from its reference, never the speeds.
  [[nodiscard]] FrameBroadcast broadcast(double t) const;

  [[nodiscard]] Pose2 estimate() const;
  /// The estimate's covariance over (x, y, θ): m², m·rad, rad².
  [[nodiscard]] Eigen::Matrix3d estimate_covariance() const { return localizer_.covariance(); }
  [[nodiscard]] const UwbFix& last_fix() const noexcept { return localizer_.last_fix(); }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  [[nodiscard]] std::size_t dropped_messages() const noexcept { return dropped_messages_; }
  [[nodiscard]] const GapReport& gaps() const noexcept { return gaps_; }

 private:
  [[nodiscard]] bool is_follower() const noexcept { return parent_offset_.has_value(); }
  /// The failsafe of a follower whose parent went silent: brake along the current curvature, then hold.
  [[nodiscard]] AgentOutput brake(double t, double elapsed);
  /// Keeps the frame a follower steers to at t, its reference tracked, for broadcast(t).
  void steer(double t, const ReferenceState& reference) noexcept;
  /// Counts the control steps that carried the parent's state over a gap (GapReport).
  void track_gap(const GapExtrapolation& carried, double elapsed) noexcept;
  /// The safety filter on output.command against the neighbours heard, extrapolated to t.
  void keep_clear(double t, AgentOutput& output) noexcept;
  /// A pursuit law's step at time t on the reference path around `reference`, the on-line reference.
  [[nodiscard]] PursuitOutput pursue(double t, const ReferenceState& reference);

  // What every step reads and writes (begin_act, finish_act, on_odometry) first and together, then the
  // localizer, then what some steps or modes read: a step of a swarm too large for the caches then loads
  // the fewest cache lines of each robot.
  const AgentParams& params_;  ///< *shared_params_
  double parent_horizon_;  ///< params_.parent_horizon(), asked at every step: made once
  const ReferenceSource& reference_;
  std::optional<OffsetSchedule> parent_offset_;
  std::optional<FrameBroadcast> parent_state_;
  double last_parent_time_{0.0};
  double last_step_time_{0.0};
  ReferenceState last_reference_;
  Pose2 steered_;  ///< the pose of the last reference tracked, at rest with the heading it last moved with
  double steered_at_{std::numeric_limits<double>::quiet_NaN()};  ///< s: when (act() tracking a reference)
  VelocityCommand last_command_;
  VelocityCommand measured_;  ///< the body's speeds (v, ω) from the last encoder reading
  GapReport gaps_;
  bool in_gap_{false};
  Localizer localizer_;
  std::shared_ptr<const AgentParams> shared_params_;
  std::string name_;
  std::optional<OpenLoopFollower> open_loop_;  ///< a follower in open_loop mode
  std::size_t dropped_messages_{0};
  // The pursuit laws' reference path: the planned positions at the grid times k·kPathStep around now
  // (planned_ holds k = first_planned_, first_planned_ + 1, ...) and the window moved onto the on-line
  // reference, kept between steps so that each step evaluates only the grid times it newly needs.
  std::deque<Eigen::Vector2d> planned_;
  long long first_planned_{0};
  std::vector<Eigen::Vector2d> path_;
  struct HeardNeighbor {
    std::size_t id;
    NeighborState state;
    ControlledPoint point;  ///< its controlled point then, for keep_clear's bound (keeps_clear_of)
    double distance;        ///< m between the two estimates when it was heard
  };
  std::vector<HeardNeighbor> neighbors_;       ///< at most kMaxSafetyNeighbors
  std::vector<NeighborState> neighbor_now_;    ///< act()'s working memory: the neighbours extrapolated to now
  std::vector<std::size_t> obstacle_scratch_;  ///< keep_clear's working memory: the obstacles near
  std::vector<LinearConstraint> statics_;      ///< and their constraints
  HoldClock hold_;                             ///< how long the filter has held it from its reference
  /// s: how long a parent's broadcast is extrapolated with its own accelerations (AgentParams::parent_horizon).
  [[nodiscard]] double parent_horizon() const noexcept { return parent_horizon_; }
  // keep_clear's bookkeeping between steps: at most the oldest neighbour's broadcast time (s), exact after each
  // forgetting; and while the robot's controlled point, its velocity and its σ stay this close to own and
  // position_std, until `until` and no neighbour is heard, its command needs no filter (keeps_clear_of with a
  // ClearanceSlack).
  static constexpr double kClearPosition = 0.2;      ///< m
  static constexpr double kClearVelocity = 0.2;      ///< m/s
  static constexpr double kClearPositionStd = 0.02;  ///< m
  struct ClearWindow {
    double until;
    ControlledPoint own;
    double position_std;
  };
  double oldest_{std::numeric_limits<double>::infinity()};
  std::optional<ClearWindow> clear_window_;
};

}  // namespace formation
