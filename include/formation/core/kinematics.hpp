#pragma once
// Differential-drive kinematics: the project's signed convention (docs/design.md, "Conventions") and the paper's eq 11–14.

#include <Eigen/Core>

namespace formation {

/// A planar pose: position in metres, heading in radians (REP 103).
struct Pose2 {
  double x{0.0};
  double y{0.0};
  double heading{0.0};
};

struct VelocityCommand {
  double v{0.0};      ///< m/s
  double omega{0.0};  ///< rad/s
};

struct WheelSpeeds {
  double left{0.0};   ///< m/s
  double right{0.0};  ///< m/s
};

/// v_left = v − ω·l/2, v_right = v + ω·l/2 (docs/design.md, "Conventions": positive ω turns left).
[[nodiscard]] WheelSpeeds wheel_speeds(double v, double omega, double wheel_base);

/// The inverse: v = (v_left + v_right)/2, ω = (v_right − v_left)/l.
[[nodiscard]] Eigen::Vector2d body_velocity(const WheelSpeeds& wheels, double wheel_base);

/// The variances of body_velocity's (v, ω) when each wheel's speed carries independent noise of standard
/// deviation `wheel_noise_std` (m/s): σ²/2 and 2σ²/l² (m²/s², rad²/s²); v and ω are uncorrelated.
[[nodiscard]] Eigen::Vector2d body_velocity_variance(double wheel_noise_std, double wheel_base);

/// A robot's speeds as the paper computes them.
struct PaperVelocity {
  double v{0.0};        ///< m/s
  double omega{0.0};    ///< rad/s, never negative: the paper uses the unsigned radius
  double v_left{0.0};   ///< m/s
  double v_right{0.0};  ///< m/s
};

/// Eq (11)–(14) as printed: R = 1/|κ|, ω = V/R, V_left = ω(R − l/2), V_right = ω(R + l/2). The
/// formula is right only for left turns (docs/design.md, defect 3). It is evaluated as V ∓ ω·l/2, the same
/// algebra, so that a straight segment (R = ∞) gives V on both wheels instead of ∞·0.
[[nodiscard]] PaperVelocity paper_wheel_speeds(double v, double curvature, double wheel_base);

/// Unsigned curvature 1/R of the circle through three points; 0 when they are collinear.
[[nodiscard]] double circumcircle_curvature(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                            const Eigen::Vector2d& c);

/// One step of the unicycle moving with constant v and ω for dt, integrated exactly along the arc,
/// and its Jacobians with respect to the pose (F) and to (v, ω) (G).
struct ArcStep {
  Eigen::Vector3d pose;           ///< (x, y, θ) after the step, θ wrapped to (−π, π]
  Eigen::Matrix3d F;              ///< ∂pose'/∂pose
  Eigen::Matrix<double, 3, 2> G;  ///< ∂pose'/∂(v, ω)
};

/// Exact arc integration: the chord of length v·dt·sin(φ/2)/(φ/2), φ = ω·dt, points along θ + φ/2;
/// the straight line is its φ → 0 limit, evaluated without cancellation. The data-parallel kernels' arc step
/// (docs/design.md, "The data-parallel core") on one robot, with their sine and cosine (within an ulp of libm's
/// for |angle| ≤ 20 rad): the same bits on every instruction set as the World's bodies and PoseEkf's arrays.
[[nodiscard]] ArcStep unicycle_arc_step(const Eigen::Vector3d& pose, double v, double omega, double dt);

}  // namespace formation
