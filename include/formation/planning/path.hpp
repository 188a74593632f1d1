#pragma once
// The leader's geometric path (paper section 2.1). Every path kind is stored the same way, as a chain of
// planar polynomial segments p(u) = Σ c_k·u^k with u ∈ [0, 1] on each, so that arc length, curvature and
// everything downstream of them work unchanged for the paper's y(x) cubic and for parametric paths.

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "formation/core/enum_names.hpp"
#include "formation/core/kinematics.hpp"

namespace formation {

enum class PathKind {
  cubic,      ///< the paper's y(x) between the two poses
  hermite,    ///< cubic legs through the waypoints
  quintic,    ///< quintic legs through the waypoints, zero curvature at each
  automatic,  ///< quintic legs along a route the planner finds round the obstacles (route.hpp)
};

[[nodiscard]] std::string to_string(PathKind kind);

inline constexpr EnumName<PathKind> kPathKindNames[]{
    {PathKind::cubic, "cubic"},
    {PathKind::hermite, "hermite"},
    {PathKind::quintic, "quintic"},
    {PathKind::automatic, "auto"}};

/// One polynomial piece of degree ≤ 5, parameter u ∈ [0, 1].
struct PolynomialSegment {
  std::array<Eigen::Vector2d, 6> coefficients{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(),
                                              Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(),
                                              Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};

  /// The derivative of order `order` (0…3) with respect to u.
  [[nodiscard]] Eigen::Vector2d derivative(double u, int order) const {
    // Horner's rule on the differentiated coefficients k!/(k−order)!·c_k; inline, so that a constant order
    // unrolls (it is the innermost call of the arc-length inversion).
    constexpr double kFactors[4][6]{{1, 1, 1, 1, 1, 1}, {0, 1, 2, 3, 4, 5}, {0, 0, 2, 6, 12, 20}, {0, 0, 0, 6, 24, 60}};
    Eigen::Vector2d result = Eigen::Vector2d::Zero();
    for (int k = 5; k >= order; --k) {
      result = result * u + kFactors[order][k] * coefficients[static_cast<std::size_t>(k)];
    }
    return result;
  }
};

/// Position and the first three derivatives with respect to the path parameter.
struct PathPoint {
  Eigen::Vector2d position;
  Eigen::Vector2d d1;
  Eigen::Vector2d d2;
  Eigen::Vector2d d3;

  /// Exact tangent direction through atan2 (fixes the paper's eq 16, docs/design.md, defect 2).
  [[nodiscard]] double heading() const;
  /// Signed curvature κ, positive for left turns (docs/design.md, defect 3).
  [[nodiscard]] double curvature() const;
  /// dκ/ds: how fast the curvature changes along the arc, needed for the angular acceleration.
  [[nodiscard]] double curvature_rate() const;
};

/// A path made of polynomial segments; the global parameter runs over [0, segment_count()].
class Path {
 public:
  Path(PathKind kind, std::vector<PolynomialSegment> segments);

  [[nodiscard]] PathKind kind() const noexcept { return kind_; }
  [[nodiscard]] const std::vector<PolynomialSegment>& segments() const noexcept { return segments_; }
  [[nodiscard]] std::size_t segment_count() const noexcept { return segments_.size(); }
  [[nodiscard]] double parameter_end() const noexcept { return static_cast<double>(segments_.size()); }

  /// Evaluates the path at global parameter u (clamped to [0, parameter_end()]).
  [[nodiscard]] PathPoint evaluate(double u) const;
  /// dp/du alone at global parameter u (clamped): what arc length integrates.
  [[nodiscard]] Eigen::Vector2d tangent(double u) const;

  /// The y(x) coefficients [a0, a1, a2, a3] of the paper's eq (1), for a `cubic` path.
  [[nodiscard]] const std::optional<std::array<double, 4>>& cubic_coefficients() const noexcept {
    return cubic_coefficients_;
  }
  void set_cubic_coefficients(const std::array<double, 4>& coefficients) { cubic_coefficients_ = coefficients; }

 private:
  /// The segment that holds global parameter u (clamped), and u local to it.
  [[nodiscard]] std::pair<const PolynomialSegment*, double> locate(double u) const;

  PathKind kind_;
  std::vector<PolynomialSegment> segments_;
  std::optional<std::array<double, 4>> cubic_coefficients_;
};

/// Solves eq (2) for the coefficients [a0, a1, a2, a3] of eq (1). Throws ParameterError (on the
/// heading's key) outside the domain where y(x) can describe the path (docs/design.md, defect 1): cos θ1, cos θ2
/// and x2 − x1 must all have the same non-zero sign.
[[nodiscard]] std::array<double, 4> solve_cubic_coefficients(const Pose2& start, const Pose2& goal);

/// The paper's cubic y(x) as a path, travelled from start.x to goal.x (toward +x or −x).
[[nodiscard]] Path make_cubic_path(const Pose2& start, const Pose2& goal);

/// The lengths of a leg's end tangents |p'(0)| and |p'(1)|, m per unit of u.
struct TangentLengths {
  double start{1.0};
  double end{1.0};
};

/// One polynomial leg between two poses for a parametric path, with end tangents along both headings.
/// `hermite` is a cubic; `quintic` also has zero second derivative, hence zero curvature, at both ends.
[[nodiscard]] PolynomialSegment make_leg(PathKind kind, const Pose2& start, const Pose2& goal,
                                         const TangentLengths& lengths);

/// How much a leg bends: its bending energy ∫κ² ds (1/m) and its arc length L (m).
struct LegBending {
  double energy{0.0};
  double length{0.0};
};

/// ∫κ² ds and the arc length of a leg, by adaptive Simpson quadrature (refined where |p'| dips, so a
/// near-cusp's curvature spike is not missed).
[[nodiscard]] LegBending leg_bending(const PolynomialSegment& leg);

/// ∫κ² ds of a leg.
[[nodiscard]] double bending_energy(const PolynomialSegment& leg);

/// The dimensionless cost the tangent lengths minimise: L·∫κ² ds. By Cauchy–Schwarz it is at least
/// (∫|κ| ds)², the square of the total turning, with equality only for constant |κ| (a circular arc).
/// Unlike ∫κ² ds alone, which falls as 1/R when a loop of radius R grows, it is unchanged by scaling a
/// curve, so it does not reward a turn for being made wider, and it charges for every extra turn.
[[nodiscard]] double bending_cost(const PolynomialSegment& leg);

/// The range searched for each tangent length, as a ratio to the chord.
inline constexpr double kMinTangentRatio = 0.05;
inline constexpr double kMaxTangentRatio = 4.0;

/// The tangent lengths that minimise bending_cost, each in [kMinTangentRatio, kMaxTangentRatio] × the
/// chord: a 17 × 17 grid in log ratio, refined by compass search. Short tangents make a tight turn at an
/// end and long ones swing out into a loop that turns further than it needs; the minimum spreads the
/// least turning as evenly as it can, for any pair of headings, U-turns included. Two free lengths
/// contain the paper's y(x) cubic (lengths |Δx|/|cos θ| at each end), so wherever those are within the
/// searched range (|θ| up to about 75° from the chord) the chosen Hermite leg bends no more than the
/// paper's path, as tested. Heading pairs that need a loop (the goal heading pointing back at the start)
/// have a cost that keeps falling slowly as the loop widens; the cap keeps such a loop within a few chords.
[[nodiscard]] TangentLengths best_tangent_lengths(PathKind kind, const Pose2& start, const Pose2& goal);

/// A waypoint of a route; without a heading the route chooses one (Catmull–Rom: along the chord from
/// the previous point to the next).
struct Waypoint {
  double x{0.0};
  double y{0.0};
  std::optional<double> heading;  ///< rad
};

/// A parametric path through the poses `start`, `via`…, `goal` (kind hermite or quintic): one leg
/// between each pair, with continuous tangent direction (hermite) or also continuous, zero,
/// curvature at the joints (quintic). Throws ParameterError for a cubic or auto kind, coincident points, or a
/// waypoint without a heading whose neighbours coincide.
[[nodiscard]] Path make_route(PathKind kind, const Pose2& start, const std::vector<Waypoint>& via, const Pose2& goal);

/// The poses make_route joins, with the headings it chooses for waypoints without one; throws the
/// ParameterErrors that make_route throws, without building the legs (what validation needs).
[[nodiscard]] std::vector<Pose2> route_poses(PathKind kind, const Pose2& start, const std::vector<Waypoint>& via,
                                             const Pose2& goal);

}  // namespace formation
