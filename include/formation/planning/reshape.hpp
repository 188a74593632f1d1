#pragma once
// Reshaping a formation: a follower's offset that moves from one place to another over a transition, the
// assignment of followers to new places and the closest approach during the move (docs/design.md,
// "Reshaping"). Free functions and value types; plan.cpp builds the schedules from formation.transitions.

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "formation/planning/follower.hpp"
#include "formation/planning/formation_shape.hpp"

namespace formation {

/// The quintic smooth step q(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on τ ∈ [0, 1] (clamped outside) and its first two
/// derivatives in τ: q, q' and q'' are 0 at τ = 0 and q = 1, q' = q'' = 0 at τ = 1, so an offset that
/// follows it starts and ends at rest, without a jump in its acceleration.
struct SmoothStep {
  double value{0.0};
  double rate{0.0};   ///< dq/dτ
  double accel{0.0};  ///< d²q/dτ²
};
[[nodiscard]] SmoothStep smooth_step(double tau);

/// One move of a follower's offset from `from` to `to`, along the straight line between them, over
/// [start_s, start_s + duration_s] with the smooth step in time.
struct OffsetMove {
  double start_s{0.0};
  double duration_s{1.0};
  Eigen::Vector2d from{Eigen::Vector2d::Zero()};
  Eigen::Vector2d to{Eigen::Vector2d::Zero()};
};

/// A follower's offset in its parent's frame over time: constant but for its moves.
class OffsetSchedule {
 public:
  OffsetSchedule() = default;
  /// A constant offset: what every follower of a formation without transitions has.
  // Implicit, so that a plain offset is a schedule wherever one is taken (RobotAgent, tests).
  OffsetSchedule(const Eigen::Vector2d& offset) : initial_(offset) {}
  /// Throws std::invalid_argument unless each move starts where and after the one before it ends, the
  /// first at `initial`, every duration positive.
  OffsetSchedule(const Eigen::Vector2d& initial, std::vector<OffsetMove> moves);

  [[nodiscard]] const Eigen::Vector2d& initial() const noexcept { return initial_; }
  [[nodiscard]] const std::vector<OffsetMove>& moves() const noexcept { return moves_; }
  [[nodiscard]] bool constant() const noexcept { return moves_.empty(); }
  /// The offset and its time derivatives at time t (s).
  [[nodiscard]] OffsetMotion at(double t) const;

 private:
  Eigen::Vector2d initial_{Eigen::Vector2d::Zero()};
  std::vector<OffsetMove> moves_;
};

/// An offset's motion in time as rates per metre of the leader's arc length s, while the leader moves at
/// v = ds/dt > 0 with a = dv/dt: o' = ȯ/v, o'' = (ö − a·o')/v². At v = 0 the rates are zero: a plan's
/// offsets move only while the leader does (they start and end at rest).
[[nodiscard]] OffsetMotion offset_along_path(const OffsetMotion& motion, double v, double a);

/// The assignment of n followers at `from` to n places `to` that minimises Σ|from_i − to_place(i)|²
/// (Kuhn–Munkres, the Hungarian algorithm, O(n³)): element i is follower i's place. With one smooth step
/// for all, this assignment keeps every pair (a_i − a_j)·(b_i − b_j) ≥ 0, so no two followers meet and each
/// pair stays at least min(|a_i − a_j|, |b_i − b_j|)/√2 apart (Turpin, Michael and Kumar, "CAPT:
/// Concurrent assignment and planning of trajectories for multiple robots", IJRR 2014). Throws
/// std::invalid_argument unless the sizes agree and are at most kMaxReshapeFollowers.
[[nodiscard]] std::vector<std::size_t> assign_places(const std::vector<Eigen::Vector2d>& from,
                                                     const std::vector<Eigen::Vector2d>& to);

/// The closest two points come while both move on straight lines (a_i → b_i, a_j → b_j) with the same
/// smooth step: the distance from the origin to the segment from a_i − a_j to b_i − b_j, exactly.
[[nodiscard]] double transition_distance(const Eigen::Vector2d& a_i, const Eigen::Vector2d& b_i,
                                         const Eigen::Vector2d& a_j, const Eigen::Vector2d& b_j);

/// The closest pair during a transition of the points `from` → `to` (index i, j with i < j) and its distance.
struct TransitionApproach {
  std::size_t i{0};
  std::size_t j{0};
  double distance_m{0.0};
};
/// Every pair by transition_distance, O(n²) for at most kMaxReshapeFollowers + 1 points; none for fewer than 2.
[[nodiscard]] TransitionApproach closest_during_transition(const std::vector<Eigen::Vector2d>& from,
                                                           const std::vector<Eigen::Vector2d>& to);

/// The places of `shape` for `count` followers of the leader: `own` (the formation's own offsets) for
/// formation, a column or a line `spacing` apart, or the listed places. Throws ParameterError(key) when a
/// listed shape has another number of places.
[[nodiscard]] std::vector<Eigen::Vector2d> shape_places(const ShapeSpec& shape, const std::vector<Eigen::Vector2d>& own,
                                                        double spacing, const std::string& key);

/// "column", "line", "formation" or "listed".
[[nodiscard]] std::string shape_name(const ShapeSpec& shape);

}  // namespace formation
