#include "formation/planning/path.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "formation/core/angles.hpp"
#include "formation/core/validation.hpp"

namespace formation {

std::string to_string(PathKind kind) { return enum_name<PathKind>(kPathKindNames, kind); }

namespace {
double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }
}  // namespace

double PathPoint::heading() const { return std::atan2(d1.y(), d1.x()); }

double PathPoint::curvature() const {
  const double speed = d1.norm();
  if (speed == 0.0) return 0.0;
  return cross(d1, d2) / (speed * speed * speed);
}

double PathPoint::curvature_rate() const {
  // κ = c/|p'|³ with c = p'×p''; dκ/du = (p'×p''')/|p'|³ − 3·c·(p'·p'')/|p'|⁵, and ds = |p'|·du.
  const double speed = d1.norm();
  if (speed == 0.0) return 0.0;
  const double speed2 = speed * speed;
  const double dkappa_du =
      cross(d1, d3) / (speed2 * speed) - 3.0 * cross(d1, d2) * d1.dot(d2) / (speed2 * speed2 * speed);
  return dkappa_du / speed;
}

Path::Path(PathKind kind, std::vector<PolynomialSegment> segments) : kind_(kind), segments_(std::move(segments)) {
  if (segments_.empty()) throw std::invalid_argument("a path needs at least one segment");
}

std::pair<const PolynomialSegment*, double> Path::locate(double u) const {
  const double clamped = std::clamp(u, 0.0, parameter_end());
  const auto index = std::min(static_cast<std::size_t>(clamped), segments_.size() - 1);
  return {&segments_[index], clamped - static_cast<double>(index)};
}

PathPoint Path::evaluate(double u) const {
  const auto [segment, local] = locate(u);
  return {segment->derivative(local, 0), segment->derivative(local, 1), segment->derivative(local, 2),
          segment->derivative(local, 3)};
}

Eigen::Vector2d Path::tangent(double u) const {
  const auto [segment, local] = locate(u);
  return segment->derivative(local, 1);
}

std::array<double, 4> solve_cubic_coefficients(const Pose2& start, const Pose2& goal) {
  const double dx = goal.x - start.x;
  if (dx == 0.0) {
    throw ParameterError("leader.goal.x", format_value(goal.x) +
                                              " equals leader.start.x: a cubic y(x) needs x to change between "
                                              "start and goal; use leader.path: hermite");
  }
  const double direction = dx > 0.0 ? 1.0 : -1.0;
  const char* toward = dx > 0.0 ? "+x" : "-x";
  const auto check_heading = [&](const char* key, double heading) {
    if (std::cos(heading) * direction <= 1e-9) {
      throw ParameterError(
          key, format_value(rad_to_deg(heading)) + " deg is outside the cubic path's domain: the goal lies toward " +
                   toward + ", so y(x) can only describe headings that point toward " + toward +
                   (dx > 0.0 ? " (strictly between -90 and 90 deg)" : " (strictly beyond +-90 deg)") +
                   "; tan(heading) in eq (2) would fold it into the wrong quadrant (the paper's Fig. 6). "
                   "Use leader.path: hermite for any heading");
    }
  };
  check_heading("leader.start.heading_deg", start.heading);
  check_heading("leader.goal.heading_deg", goal.heading);

  // Eq (2), solved with a rank-revealing factorisation so that an ill-posed system cannot pass silently.
  Eigen::Matrix4d system;
  system << 1.0, start.x, start.x * start.x, start.x * start.x * start.x,  //
      1.0, goal.x, goal.x * goal.x, goal.x * goal.x * goal.x,              //
      0.0, 1.0, 2.0 * start.x, 3.0 * start.x * start.x,                    //
      0.0, 1.0, 2.0 * goal.x, 3.0 * goal.x * goal.x;
  const Eigen::Vector4d rhs(start.y, goal.y, std::tan(start.heading), std::tan(goal.heading));
  const Eigen::Vector4d a = system.colPivHouseholderQr().solve(rhs);
  return {a[0], a[1], a[2], a[3]};
}

Path make_cubic_path(const Pose2& start, const Pose2& goal) {
  const std::array<double, 4> a = solve_cubic_coefficients(start, goal);
  // Substitute x = x1 + Δ·u so that the path is a parametric polynomial like every other kind:
  // y(x1 + Δu) = Σ_k b_k u^k with b_k = Δ^k · Σ_{j≥k} a_j·C(j,k)·x1^(j−k).
  const double x1 = start.x;
  const double delta = goal.x - start.x;
  PolynomialSegment segment;
  segment.coefficients[0] = {x1, 0.0};
  segment.coefficients[1] = {delta, 0.0};
  const std::array<std::array<double, 4>, 4> binomial{{{1, 0, 0, 0}, {1, 1, 0, 0}, {1, 2, 1, 0}, {1, 3, 3, 1}}};
  double delta_power = 1.0;
  for (std::size_t k = 0; k < 4; ++k) {
    double b = 0.0;
    for (std::size_t j = k; j < 4; ++j) b += a[j] * binomial[j][k] * std::pow(x1, static_cast<double>(j - k));
    segment.coefficients[k].y() = b * delta_power;
    delta_power *= delta;
  }
  Path path(PathKind::cubic, {segment});
  path.set_cubic_coefficients(a);
  return path;
}

PolynomialSegment make_leg(PathKind kind, const Pose2& start, const Pose2& goal, const TangentLengths& lengths) {
  const Eigen::Vector2d p0(start.x, start.y);
  const Eigen::Vector2d p1(goal.x, goal.y);
  const Eigen::Vector2d m0 = lengths.start * Eigen::Vector2d(std::cos(start.heading), std::sin(start.heading));
  const Eigen::Vector2d m1 = lengths.end * Eigen::Vector2d(std::cos(goal.heading), std::sin(goal.heading));
  PolynomialSegment leg;
  auto& c = leg.coefficients;
  c[0] = p0;
  c[1] = m0;
  if (kind == PathKind::quintic) {
    // Quintic Hermite basis with p''(0) = p''(1) = 0.
    c[3] = -10.0 * p0 - 6.0 * m0 - 4.0 * m1 + 10.0 * p1;
    c[4] = 15.0 * p0 + 8.0 * m0 + 7.0 * m1 - 15.0 * p1;
    c[5] = -6.0 * p0 - 3.0 * m0 - 3.0 * m1 + 6.0 * p1;
  } else {
    c[2] = -3.0 * p0 - 2.0 * m0 + 3.0 * p1 - m1;
    c[3] = 2.0 * p0 + m0 - 2.0 * p1 + m1;
  }
  return leg;
}

namespace {

// κ²·|p'| and |p'| at one parameter, with what the refinement below needs to know about p' there.
struct BendingSample {
  double integrand{0.0};
  double speed{0.0};
  double d2{0.0};
};

BendingSample bending_sample(const PolynomialSegment& leg, double u) {
  const Eigen::Vector2d d1 = leg.derivative(u, 1);
  const Eigen::Vector2d d2 = leg.derivative(u, 2);
  const double kappa = PathPoint{Eigen::Vector2d::Zero(), d1, d2, Eigen::Vector2d::Zero()}.curvature();
  return {kappa * kappa * d1.norm(), d1.norm(), d2.norm()};
}

// Simpson's rule for ∫κ²·|p'| du and ∫|p'| du over [u0, u1], the cell halved until p' changes by at
// most a quarter of its length across it. Where |p'| dips toward zero (a near-cusp) κ spikes over a
// width ~ min|p'|/|p''| of u, far narrower than any fixed grid's cell: a fixed grid misses the spike,
// and best_tangent_lengths would then pick exactly such a leg, on which the robot stops and turns on the spot.
LegBending bending_cell(const PolynomialSegment& leg, double u0, const BendingSample& s0, double u1,
                        const BendingSample& s1, int depth) {
  constexpr double kMaxChange = 0.25;
  constexpr int kMaxDepth = 40;
  const double width = u1 - u0;
  const double um = 0.5 * (u0 + u1);
  const BendingSample sm = bending_sample(leg, um);
  // p'' can grow between the nodes: bound it with the third derivative at the middle.
  const double max_d2 = std::max({s0.d2, sm.d2, s1.d2}) + 0.5 * width * leg.derivative(um, 3).norm();
  const double min_speed = std::min({s0.speed, sm.speed, s1.speed});
  if (depth < kMaxDepth && width * max_d2 > kMaxChange * min_speed) {
    const LegBending left = bending_cell(leg, u0, s0, um, sm, depth + 1);
    const LegBending right = bending_cell(leg, um, sm, u1, s1, depth + 1);
    return {left.energy + right.energy, left.length + right.length};
  }
  return {width / 6.0 * (s0.integrand + 4.0 * sm.integrand + s1.integrand),
          width / 6.0 * (s0.speed + 4.0 * sm.speed + s1.speed)};
}

}  // namespace

LegBending leg_bending(const PolynomialSegment& leg) {
  // Adaptive Simpson's rule over u, from 16 cells.
  constexpr int kCells = 16;
  LegBending sum;
  BendingSample left = bending_sample(leg, 0.0);
  for (int i = 0; i < kCells; ++i) {
    const double u0 = static_cast<double>(i) / kCells;
    const double u1 = static_cast<double>(i + 1) / kCells;
    const BendingSample right = bending_sample(leg, u1);
    const LegBending cell = bending_cell(leg, u0, left, u1, right, 0);
    sum.energy += cell.energy;
    sum.length += cell.length;
    left = right;
  }
  return sum;
}

double bending_energy(const PolynomialSegment& leg) { return leg_bending(leg).energy; }

double bending_cost(const PolynomialSegment& leg) {
  const LegBending bending = leg_bending(leg);
  return bending.energy * bending.length;
}

TangentLengths best_tangent_lengths(PathKind kind, const Pose2& start, const Pose2& goal) {
  const double chord = std::hypot(goal.x - start.x, goal.y - start.y);
  // Searched in log space, as ratios to the chord. A small pull toward the chord length breaks the tie on
  // straight legs, where every length gives κ = 0.
  const auto cost = [&](double log_start, double log_end) {
    return bending_cost(make_leg(kind, start, goal, {chord * std::exp(log_start), chord * std::exp(log_end)})) +
           1e-6 * (log_start * log_start + log_end * log_end);
  };
  const double low = std::log(kMinTangentRatio);
  const double high = std::log(kMaxTangentRatio);
  // A grid first, because the cost has several minima (turning either way, with or without a loop) ...
  constexpr int kGrid = 16;
  const double step = (high - low) / kGrid;
  double best_start = low;
  double best_end = low;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= kGrid; ++i) {
    for (int j = 0; j <= kGrid; ++j) {
      const double value = cost(low + step * i, low + step * j);
      if (value < best_cost) {
        best_cost = value;
        best_start = low + step * i;
        best_end = low + step * j;
      }
    }
  }
  // ... then a compass search from the best grid point, halving the step until it is 1e-9 in log ratio.
  for (double delta = step; delta > 1e-9;) {
    bool moved = false;
    for (const auto& [di, dj] :
         std::array<std::pair<int, int>, 8>{{{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, -1}, {1, -1}, {-1, 1}}}) {
      const double ls = std::clamp(best_start + di * delta, low, high);
      const double le = std::clamp(best_end + dj * delta, low, high);
      if (ls == best_start && le == best_end) continue;  // clamped back onto the best point
      const double value = cost(ls, le);
      if (value < best_cost) {
        best_cost = value;
        best_start = ls;
        best_end = le;
        moved = true;
      }
    }
    if (!moved) delta *= 0.5;
  }
  return {chord * std::exp(best_start), chord * std::exp(best_end)};
}

std::vector<Pose2> route_poses(PathKind kind, const Pose2& start, const std::vector<Waypoint>& via, const Pose2& goal) {
  if (kind == PathKind::cubic) {
    throw ParameterError("leader.path",
                         "cubic describes a single y(x) between two poses; a route needs hermite or quintic");
  }
  if (kind == PathKind::automatic) {
    throw ParameterError("leader.path", "auto finds its waypoints among the obstacles when planning (find_route); a "
                                        "route through given poses needs hermite or quintic");
  }
  const auto key_of = [&](std::size_t point) {
    return point == via.size() + 1 ? std::string("leader.goal") : "leader.waypoints[" + std::to_string(point - 1) + "]";
  };
  const auto describe = [](const Eigen::Vector2d& p) {
    return "(" + format_value(p.x()) + ", " + format_value(p.y()) + ")";
  };
  std::vector<Eigen::Vector2d> points{{start.x, start.y}};
  for (const Waypoint& w : via) points.emplace_back(w.x, w.y);
  points.emplace_back(goal.x, goal.y);
  for (std::size_t i = 1; i < points.size(); ++i) {
    if ((points[i] - points[i - 1]).norm() < 1e-9) {
      throw ParameterError(key_of(i), describe(points[i]) + " coincides with the previous point of the route");
    }
  }
  std::vector<Pose2> poses{start};
  for (std::size_t i = 0; i < via.size(); ++i) {
    const Eigen::Vector2d chord = points[i + 2] - points[i];
    if (!via[i].heading && chord.norm() < 1e-9) {
      // Out and back to the same point (a closed route through one waypoint): no direction to follow.
      throw ParameterError("leader.waypoints[" + std::to_string(i) + "].heading_deg",
                           "is needed: the points before and after this waypoint are both " + describe(points[i]) +
                               ", so no heading can be chosen");
    }
    poses.push_back({via[i].x, via[i].y, via[i].heading.value_or(std::atan2(chord.y(), chord.x()))});
  }
  poses.push_back(goal);
  for (std::size_t i = 1; i < poses.size(); ++i) {
    // Both headings along the line through the two points: the leg's polynomial stays on that line, and
    // unless both point from the first point to the second it must stop and reverse on it (a cusp, where
    // the heading flips by 180° at once), whatever the tangent length.
    const Eigen::Vector2d chord = (points[i] - points[i - 1]).normalized();
    const Eigen::Vector2d t0(std::cos(poses[i - 1].heading), std::sin(poses[i - 1].heading));
    const Eigen::Vector2d t1(std::cos(poses[i].heading), std::sin(poses[i].heading));
    if (std::abs(cross(chord, t0)) < 1e-9 && std::abs(cross(chord, t1)) < 1e-9 &&
        !(chord.dot(t0) > 0.0 && chord.dot(t1) > 0.0)) {
      throw ParameterError(
          key_of(i), "a leg from " + describe(points[i - 1]) + " to " + describe(points[i]) + " with headings " +
                         format_value(rad_to_deg(poses[i - 1].heading)) + " and " +
                         format_value(rad_to_deg(poses[i].heading)) +
                         " deg, both along the line between them, not both pointing from the first to the "
                         "second, would have to stop and reverse on that line (a cusp); add a waypoint off the line");
    }
  }
  return poses;
}

Path make_route(PathKind kind, const Pose2& start, const std::vector<Waypoint>& via, const Pose2& goal) {
  const std::vector<Pose2> poses = route_poses(kind, start, via, goal);
  std::vector<PolynomialSegment> legs;
  for (std::size_t i = 1; i < poses.size(); ++i) {
    legs.push_back(make_leg(kind, poses[i - 1], poses[i], best_tangent_lengths(kind, poses[i - 1], poses[i])));
  }
  return Path(kind, std::move(legs));
}

}  // namespace formation
