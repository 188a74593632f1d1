#pragma once
// Follower references from the leader's pose: homogeneous transformation (paper eq 15–21), the exact
// velocity of a point carried by the leader's frame (docs/design.md, defect 6), and the paper's numerical
// velocities (eq 22–25).

#include <Eigen/Core>
#include <vector>

#include "formation/core/kinematics.hpp"
#include "formation/planning/trajectory.hpp"

namespace formation {

/// A follower's offset in its parent's frame and its first two derivatives: in time (m/s, m/s²) or, for
/// the geometry along the leader's arc length, per metre of s. Zero rates for a rigid formation.
struct OffsetMotion {
  Eigen::Vector2d offset{Eigen::Vector2d::Zero()};  ///< m
  Eigen::Vector2d rate{Eigen::Vector2d::Zero()};    ///< ȯ
  Eigen::Vector2d accel{Eigen::Vector2d::Zero()};   ///< ö
};

/// Eq (15)/(19)/(21): P_global = O_leader + R(θ)·P_leader.
[[nodiscard]] Eigen::Vector2d follower_position(const Eigen::Vector2d& parent_position, double parent_heading,
                                                const Eigen::Vector2d& offset);

/// The exact motion of the point at `offset` in a moving frame: ṗ = ṗ_L + ω·J·R(θ)·o and
/// p̈ = p̈_L + α·J·R(θ)·o − ω²·R(θ)·o. The result's heading, ω and α are those of the robot that
/// drives through that point (see follower_reference).
[[nodiscard]] FrameMotion attached_point_motion(const FrameMotion& frame, const Eigen::Vector2d& offset);
/// The same with (cos, sin) of the frame's heading given: what every follower of one frame shares.
[[nodiscard]] FrameMotion attached_point_motion(const FrameMotion& frame, const Eigen::Vector2d& offset,
                                                const Eigen::Vector2d& heading);

/// The same for an offset that moves in the frame (a formation changing shape): ṗ = ṗ_L + ω·J·R·o + R·ȯ and
/// p̈ = p̈_L + α·J·R·o − ω²·R·o + 2·ω·J·R·ȯ + R·ö (the last two: Coriolis and the offset's own acceleration).
/// With the frame and the offset both given along s, the result is the point's geometry along s.
[[nodiscard]] FrameMotion attached_point_motion(const FrameMotion& frame, const OffsetMotion& offset,
                                                const Eigen::Vector2d& heading);

/// (cos θ, sin θ).
[[nodiscard]] Eigen::Vector2d heading_vector(double heading);

/// A differential-drive reference through a moving point: heading along its velocity, v = ±|ṗ|
/// (negative when the velocity points against `forward_heading`, i.e. the robot would have to
/// reverse), ω = (ṗ × p̈)/|ṗ|², κ = ω/v and the wheel speeds. At rest the heading follows p̈, the
/// direction the point is about to move in, and ω falls back to `rest_omega`.
[[nodiscard]] ReferenceState reference_from_motion(double t, const FrameMotion& point, double forward_heading,
                                                   double rest_omega, double wheel_base);
/// The same with `forward` = heading_vector(forward_heading) given.
[[nodiscard]] ReferenceState reference_from_motion(double t, const FrameMotion& point, double forward_heading,
                                                   const Eigen::Vector2d& forward, double rest_omega,
                                                   double wheel_base);

/// The same reference from the point's geometry along the leader's arc length s (`point.velocity` =
/// dp/ds, `point.acceleration` = d²p/ds²) while the leader moves at v ≥ 0 with acceleration a: v_f = ±v·|p'|,
/// ω = v·(p' × p'')/|p'|², κ = ω/v_f, heading along ±p'. Unlike the time form it stays exact when the
/// formation stands still (the heading is the direction the point moves in, ω = 0), so a tree's deep
/// followers divide by no vanishing speed. Where p' vanishes (the point is the frame's centre of
/// rotation) the heading is `forward_heading` and ω = v·`rest_turn` (rad per metre of s).
[[nodiscard]] ReferenceState reference_from_geometry(double t, const FrameMotion& point, double forward_heading,
                                                     double rest_turn, double v, double a, double wheel_base);
/// The same with `forward` = heading_vector(forward_heading) given.
[[nodiscard]] ReferenceState reference_from_geometry(double t, const FrameMotion& point, double forward_heading,
                                                     const Eigen::Vector2d& forward, double rest_turn, double v,
                                                     double a, double wheel_base);

/// What reference_from_geometry makes of a point's geometry along s without its angle: the unit vector of its
/// heading, ±p'/|p'| (`forward` where p' vanishes), its signed metres per metre of the leader's arc ±|p'| and its
/// turn per metre (p' × p'')/|p'|² (`rest_turn` where p' vanishes). The same formulas, to the bit.
struct GeometryTurn {
  Eigen::Vector2d heading{1.0, 0.0};
  double gain{0.0};  ///< v_f / v, negative when the robot would have to reverse
  double turn{0.0};  ///< rad per metre of s
};
[[nodiscard]] GeometryTurn turn_from_geometry(const FrameMotion& point, const Eigen::Vector2d& forward, double rest_turn);

/// Eq (22)–(25) on desired positions sampled at `times`: V = |p_k − p_(k−1)|/Δt, R from the circle
/// through p_(k−1), p_k, p_(k+1), ω = V/R, wheels ω(R ∓ l/2). The first sample has V = 0; the last
/// reuses the previous radius. Throws std::invalid_argument unless there is one time per position and
/// the times increase.
[[nodiscard]] std::vector<PaperVelocity> paper_follower_velocities(const std::vector<Eigen::Vector2d>& positions,
                                                                   const std::vector<double>& times, double wheel_base);

/// The exact reference of the follower at `offset` in its parent's frame: eq (15)–(21) for the position,
/// docs/design.md, defect 6 for the velocities.
[[nodiscard]] ReferenceState follower_reference(double t, const FrameMotion& parent, const Eigen::Vector2d& offset,
                                                double wheel_base);
/// The same at a moving offset: its rate and acceleration enter the follower's velocity and acceleration.
[[nodiscard]] ReferenceState follower_reference(double t, const FrameMotion& parent, const OffsetMotion& offset,
                                                double wheel_base);
/// Both with `heading` = heading_vector(parent.heading) given, the one (cos, sin) that all the parent's
/// followers share: the same values, to the bit.
[[nodiscard]] ReferenceState follower_reference(double t, const FrameMotion& parent, const Eigen::Vector2d& offset,
                                                const Eigen::Vector2d& heading, double wheel_base);
[[nodiscard]] ReferenceState follower_reference(double t, const FrameMotion& parent, const OffsetMotion& offset,
                                                const Eigen::Vector2d& heading, double wheel_base);

}  // namespace formation
