#pragma once
// `leader.path: auto`: the route a whole formation can drive among the obstacles (docs/design.md, "Routes
// among obstacles"). The formation is a disc of its footprint radius around the leader; the leader's
// shortest polyline keeping that radius (plus a margin) from every obstacle comes from a visibility graph
// searched by A*, and its corners become the waypoints of quintic legs with continuous curvature, repaired
// where a leg swings closer than the footprint. Free functions, so that a caller may search with another footprint.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "formation/core/kinematics.hpp"
#include "formation/planning/formation_shape.hpp"
#include "formation/planning/obstacles.hpp"
#include "formation/planning/path.hpp"
#include "formation/planning/planning_params.hpp"

namespace formation {

/// The most obstacles, and the most polygon vertices over all of them, that `auto` searches among: the
/// graph has a few nodes per vertex and the search is quadratic in them at worst.
inline constexpr std::size_t kMaxRouteObstacles = 2000;
inline constexpr std::size_t kMaxRouteVertices = 20000;
/// The margin the search keeps beyond the footprint, as a fraction of the footprint radius: room for the
/// smooth legs to swing a little wider than the polyline's corners.
inline constexpr double kRouteMargin = 0.05;
/// Rounds of repair: each halves the legs that come closer than the footprint.
inline constexpr int kMaxRouteRepairs = 12;
/// The largest angle a node of the graph's offset rings turns around an obstacle's vertex (rad): the rings
/// circumscribe the grown obstacles, at most 1/cos(7.5°) − 1 ≈ 0.9% beyond them (circles: 24 corners).
inline constexpr double kRouteRingStep = 0.2617993877991494;  // π/12

/// How far a robot of the formation can be from the leader, m: the longest chain of follower offsets from
/// the leader to any follower (the offsets' norms added along the chain, each in its parent's frame).
[[nodiscard]] double formation_reach(const std::vector<FollowerSpec>& followers);

/// The shortest polyline from `from` to `to` whose every point is at least `radius` from every obstacle
/// (and from the arena's walls, inside it): A* (Hart, Nilsson, Raphael 1968) over the visibility graph
/// (Lozano-Pérez, Wesley 1979) of rings circumscribing the obstacles grown by `radius`, only edges tangent
/// to the rings at both ends. Empty when no such polyline exists in the graph (or an end is not clear);
/// otherwise from `from` to `to`, both included.
[[nodiscard]] std::vector<Eigen::Vector2d> shortest_clear_polyline(const ObstacleField& field,
                                                                   const Eigen::Vector2d& from,
                                                                   const Eigen::Vector2d& to, double radius);

enum class RouteStatus {
  found,    ///< `waypoints` lead the formation clear of every obstacle
  blocked,  ///< no route: `reason` names the obstacles that close the way and the narrowest passage
  end_blocked,  ///< the start, the goal or a given waypoint is closer than the footprint to an obstacle
  too_large,    ///< more obstacles or vertices than the search takes (kMaxRouteObstacles, kMaxRouteVertices)
  unsmoothed,   ///< a polyline exists, but its legs still came too close after kMaxRouteRepairs rounds
};

/// The passage that limits the widest way: near `at`, between the obstacles `a` and `b` (labels, or the
/// arena's wall), `width_m` the exact distance between them.
struct RoutePassage {
  double width_m{0.0};
  Eigen::Vector2d at{Eigen::Vector2d::Zero()};
  std::string a;
  std::string b;
};

struct Route {
  RouteStatus status{RouteStatus::found};
  std::vector<Waypoint> waypoints;        ///< between start and goal, with headings (found)
  std::vector<Eigen::Vector2d> polyline;  ///< the clear polyline the legs follow, start to goal (found)
  std::vector<PolynomialSegment> legs;    ///< the path's legs, start to goal through `waypoints` (found)
  double footprint_m{0.0};                ///< the footprint radius the route keeps from every obstacle
  double margin_m{0.0};                   ///< what the search kept beyond it
  int repairs{0};                         ///< rounds of repair that were needed
  std::string reason;                     ///< why there is no route (every other status)
  std::vector<std::string> blocking;      ///< blocked: the obstacles (labels) that close the way
  std::optional<RoutePassage> passage;    ///< blocked: the narrowest passage of the best way, if any
};

/// The route from `start` through `via` (their headings kept where given) to `goal` for a formation of
/// `footprint_radius` (formation_reach + robot.radius + robot.clearance): the shortest clear polyline between
/// each pair of consecutive points, its corners as waypoints headed along the bisector of their two
/// segments, with the curvature of the circle through each corner and its neighbours, joined by quintic
/// Hermite legs that match heading and curvature at every corner; then rounds that split every leg that
/// comes closer than the footprint (sampled densely, each sample's exact distance) at its chord's midpoint,
/// until none does. Every robot of the formation is within its reach of the leader, so clear of every
/// obstacle. Never throws for a geometry without a route: the status and `reason` say why.
[[nodiscard]] Route find_route(const ObstacleField& field, const Pose2& start, const std::vector<Waypoint>& via,
                               const Pose2& goal, double footprint_radius);

/// The footprint radius of the plan's formation: formation_reach + robot.radius + robot.clearance, m.
[[nodiscard]] double footprint_radius(const PlanningParams& params);

/// find_route for the plan's leader, formation and obstacles (leader.path: auto).
[[nodiscard]] Route plan_route(const PlanningParams& params);

/// The leader's path: the paper's cubic, the route through the given waypoints, or (auto) the route that
/// plan_route finds; throws ParameterError on `leader.path` with the route's reason when it finds none.
[[nodiscard]] Path leader_path(const PlanningParams& params);

}  // namespace formation
