#pragma once
// The safety filter every robot runs after its tracking law and before its wheel limits: the command
// (v, ω) changed as little as possible so that the robot keeps its distance from every neighbour it
// hears. A control barrier function on a point ahead of the wheel axle (docs/design.md, "Safety at run
// time"), solved exactly: the decision is two numbers, so the quadratic program is a 2-D one.

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "formation/control/agent_status.hpp"
#include "formation/core/kinematics.hpp"
#include "formation/core/parameters.hpp"
#include "formation/planning/obstacles.hpp"
#include "formation/planning/trajectory.hpp"

namespace formation {

struct SafetyParams {
  bool enabled{true};
  double margin{0.05};             ///< m kept beyond 2·robot.radius between two robots
  double sensing_radius{3.0};      ///< m: the neighbours a robot filters against are those it hears within this
  double gain{2.0};                ///< 1/s: how fast the barrier h = d² − D² may shrink (γ of ḣ ≥ −γ·h)
  double lookahead{0.15};          ///< m: the controlled point ahead of the wheel axle
  double uncertainty_sigmas{2.0};  ///< each robot's footprint grows by this many σ of its position estimate
  double silent_time{2.0};         ///< s a neighbour that went silent is kept, as a stopped obstacle
  double deadlock_time{3.0};       ///< s held still far from the reference before a deadlock is declared

  static const std::vector<Key<SafetyParams>>& keys();
  void validate(const std::string& prefix = "safety") const;
};

/// The most neighbours one robot filters against (the nearest ones): what bounds a step's cost.
inline constexpr std::size_t kMaxSafetyNeighbors = 32;

/// What a robot broadcasts for its neighbours' filters: its estimate, its speeds, and how sure it is.
struct NeighborState {
  double t{0.0};             ///< s, when it was sent
  Pose2 pose;                ///< the sender's estimate
  double v{0.0};             ///< m/s, its body's speed from its encoders (its command leads it by the wheels' lag)
  double omega{0.0};         ///< rad/s
  double position_std{0.0};  ///< m: the square root of the largest eigenvalue of its (x, y) covariance
};

/// `state` moved along its arc to time t (at most `horizon` s ahead); stopped (v = ω = 0) once it is older
/// than `horizon`, where it is held.
[[nodiscard]] NeighborState extrapolate_neighbor(const NeighborState& state, double t, double horizon) noexcept;

/// A broadcast a robot heard: who sent it and how far it was from the listener's own broadcast of the
/// same time (std::hypot of the coordinates' differences, as PointPair::distance).
struct HeardFrom {
  std::size_t id{0};
  double distance{0.0};
};

/// Which broadcasts a robot takes, the one rule of the simulator and the DDS nodes: those within
/// `sensing_radius`, the nearest kMaxSafetyNeighbors of them (a tie to the lower id), in the order of
/// their ids. `heard` is filtered and reordered in place; never throws.
void keep_nearest(std::vector<HeardFrom>& heard, double sensing_radius) noexcept;

/// a·u ≤ b on a 2-D decision u.
struct LinearConstraint {
  Eigen::Vector2d a{Eigen::Vector2d::Zero()};
  double b{0.0};
};

/// The u closest to `target` (Euclidean) that keeps every constraint, or nothing when none does. Exact:
/// the incremental algorithm of Seidel's linear programming, for a strictly convex objective (each violated
/// constraint moves the optimum onto its line), O(m) per constraint. Never throws; nothing for non-finite input.
[[nodiscard]] std::optional<Eigen::Vector2d> closest_feasible(const Eigen::Vector2d& target,
                                                              std::span<const LinearConstraint> constraints) noexcept;

/// The filter's own robot: where it thinks it is, how sure, its size and speed limit.
struct SafetySelf {
  Pose2 pose;
  double position_std{0.0};     ///< m
  double radius{0.3};           ///< m, robot.radius
  double wheel_base{0.5};       ///< m
  double max_wheel_speed{2.5};  ///< m/s: the filtered command keeps both wheels within it
};

struct SafetyOutcome {
  VelocityCommand command;
  SafetyAction action{SafetyAction::none};
};

/// The command closest to `nominal` (in the controlled point's velocity) that keeps, for every neighbour j
/// (extrapolated to now), h = |p − p_j|² − D² with ḣ ≥ −gain·h, p the point `lookahead` ahead of each axle
/// and D = 2·radius + margin + 2·lookahead + uncertainty_sigmas·(σ + σ_j). Each robot takes the whole
/// constraint against its neighbour's broadcast velocity, so it does not rely on the neighbour to yield.
/// Never throws, never returns a non-finite command.
/// `statics`: the constraints of the obstacles and the arena (obstacle_constraints), at most
/// kMaxSafetyObstacles + 1 of them, kept as the neighbours' are.
[[nodiscard]] SafetyOutcome safety_filter(const SafetySelf& self, const VelocityCommand& nominal,
                                          std::span<const NeighborState> neighbors, const SafetyParams& params,
                                          std::span<const LinearConstraint> statics = {}) noexcept;

/// A robot's controlled point (`lookahead` ahead of its axle) and that point's velocity, ṗ = M(θ)·(v, ω), for
/// a state: what keeps_clear_of compares, computed once per heard broadcast rather than once per step.
struct ControlledPoint {
  Eigen::Vector2d position{Eigen::Vector2d::Zero()};  ///< m
  Eigen::Vector2d velocity{Eigen::Vector2d::Zero()};  ///< m/s
};
[[nodiscard]] ControlledPoint controlled_point(const Pose2& pose, double v, double omega, double lookahead) noexcept;

/// How far the robot may stray from the state keeps_clear_of was asked about while its answer stays true: for
/// `duration` s after t, with its controlled point within `position` of the one given, that point's velocity
/// within `velocity`, and its σ at most `position_std` above the one given.
struct ClearanceSlack {
  double duration{0.0};      ///< s
  double position{0.0};      ///< m
  double velocity{0.0};      ///< m/s
  double position_std{0.0};  ///< m
};

/// Whether the neighbour heard as `heard` (its controlled point `theirs`, controlled_point of the broadcast) keeps
/// its constraint of safety_filter at the command whose controlled point is `own` (controlled_point of
/// self.pose and the nominal command) once extrapolated to t (extrapolate_neighbor(heard, t, horizon)), shown
/// without extrapolating it: true when a lower bound of the constraint's slack is positive over every place and
/// velocity the neighbour's point may have at t (moved and turned along its arc, or stopped); the bound keeps the
/// relative velocity's direction, and is the constraint itself for a broadcast of time t (docs/design.md, "Safety
/// at run time"). With a `slack`, true only when that holds for every state the slack allows. When it holds for
/// every neighbour, safety_filter returns the nominal command unchanged: the filter need not be run.
/// False for non-finite input. Never throws.
[[nodiscard]] bool keeps_clear_of(const SafetySelf& self, const ControlledPoint& own, const NeighborState& heard,
                                  const ControlledPoint& theirs, double t, double horizon, const SafetyParams& params,
                                  const ClearanceSlack& slack = {}) noexcept;

/// The most obstacles one robot filters against (the nearest ones), besides the arena's walls.
inline constexpr std::size_t kMaxSafetyObstacles = 8;

/// The barrier of each obstacle within safety.sensing_radius of the controlled point (the nearest
/// kMaxSafetyObstacles) and of the arena: h = d(p) − (radius + margin + lookahead + uncertainty_sigmas·σ),
/// d the signed distance, with ḣ = ∇dᵀṗ ≥ −gain·h, as a·ṗ ≤ b, into `out` (cleared first); `scratch` is
/// working memory. Allocates only when they outgrow earlier calls.
void obstacle_constraints(const ObstacleField& field, const SafetySelf& self, const SafetyParams& params,
                          std::vector<std::size_t>& scratch, std::vector<LinearConstraint>& out);

/// When a robot is held by its filter, and when that is a deadlock. A hold begins when the filter acts while
/// the robot is farther than kFar from its reference; it begins afresh whenever the robot gets nearer (its
/// distance shrinks to kProgress of what it was when the hold began), and ends when it comes within kFar.
/// A robot that makes no such progress for `deadlock_time` is deadlocked (whether the filter still acts or,
/// the formation stopped, its tracking law has nothing left to say), and stays so until it is within kFar
/// of its reference: the deadlock rule (yield_right) brings it there.
/// The one rule of the agent's deadlock resolution and of the run's deadlock report.
struct HoldClock {
  static constexpr double kFar = 0.5;       ///< m from its reference
  static constexpr double kProgress = 0.9;  ///< a hold restarts when the distance shrinks to this share
  std::optional<double> since;              ///< s: when the current hold began; empty when not held
  double distance{0.0};                     ///< m from its reference then

  /// The step at t: whether the filter acted and how far the robot is from its reference.
  void update(double t, bool filtered, double distance_to_reference, double deadlock_time) noexcept;
  /// Held for deadlock_time or longer at t.
  [[nodiscard]] bool deadlocked(double t, double deadlock_time) const noexcept {
    return since && t - *since >= deadlock_time;
  }
};

/// The deadlock rule's command: the controlled point (`lookahead` ahead of the axle) driven toward the
/// reference's at `gain`·distance (at most `max_speed`), that approach turned 45° to the right, plus the
/// reference's own velocity. Two robots that block each other both pass on their right, as people in a
/// corridor do, and the turned approach spirals in onto the robot's place, which a tracking law whose
/// lateral correction scales with the reference's speed does not do once the formation has stopped.
[[nodiscard]] VelocityCommand yield_right(const Pose2& pose, const ReferenceState& reference, double gain,
                                          double max_speed, double lookahead) noexcept;

}  // namespace formation
