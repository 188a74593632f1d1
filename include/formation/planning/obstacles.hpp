#pragma once
// Static obstacles and the arena the robots must stay inside: the scenario's `obstacles:` and `arena:`,
// their signed distances as free functions, and ObstacleField, a uniform grid over the obstacles that
// answers "how far is the nearest obstacle" without looking at every one (docs/design.md, "Obstacles").
// Signed distances are negative inside an obstacle (and outside the arena), positive in free space.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "formation/core/parameters.hpp"

namespace formation {

enum class ObstacleShape {
  circle,   ///< a disc of `radius` around `center`
  polygon,  ///< a simple polygon (convex or not) through `vertices`, in either orientation
};

/// The most obstacles a scenario may list, and the most vertices of one polygon.
inline constexpr std::size_t kMaxObstacles = 100000;
inline constexpr std::size_t kMaxPolygonVertices = 1000;
/// m: a circle's radius; from a post (1 mm) to a lake (1000 km).
inline constexpr Range kObstacleRadius = positive(1e-3, 1e6);

struct Obstacle {
  std::string name;  ///< optional; refusals call an unnamed one obstacles[i]
  ObstacleShape shape{ObstacleShape::circle};
  Eigen::Vector2d center{Eigen::Vector2d::Zero()};  ///< m, circle
  double radius{0.0};                               ///< m, circle
  std::vector<Eigen::Vector2d> vertices;            ///< m, polygon: at least 3, the last joined to the first

  [[nodiscard]] static Obstacle circle(Eigen::Vector2d center, double radius, std::string name = {});
  [[nodiscard]] static Obstacle polygon(std::vector<Eigen::Vector2d> vertices, std::string name = {});
};

/// The rectangle the robots must stay inside: [min.x, max.x] × [min.y, max.y], m.
struct Arena {
  Eigen::Vector2d min{Eigen::Vector2d::Zero()};
  Eigen::Vector2d max{Eigen::Vector2d::Zero()};
};

/// The scenario's obstacles and arena (both empty by default: the open plane).
struct ObstacleParams {
  std::vector<Obstacle> obstacles;
  /// The arena's corners as the file gives them, [x, y] each; both empty (no arena) or both two numbers.
  std::vector<double> arena_min;
  std::vector<double> arena_max;

  [[nodiscard]] std::optional<Arena> arena() const;
  [[nodiscard]] bool empty() const noexcept { return obstacles.empty() && arena_min.empty() && arena_max.empty(); }

  /// `obstacles` (top level) and `arena.min`, `arena.max`.
  static const std::vector<Key<ObstacleParams>>& keys();
  /// Every coordinate within kCoordinate, every radius within kObstacleRadius, every polygon simple with at
  /// least 3 vertices, names unique, the arena's min below its max; throws ParameterError
  /// naming the key ("obstacles[2].polygon", "arena.max").
  void validate() const;
};

/// The name refusals and outputs give obstacle `index`: its name, or "obstacles[index]".
[[nodiscard]] std::string obstacle_label(const std::vector<Obstacle>& obstacles, std::size_t index);

/// Euclidean distance from `p` to the segment from `a` to `b`.
[[nodiscard]] double segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b);

/// Signed distance from `p` to a disc: |p − center| − radius.
[[nodiscard]] double circle_signed_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& center, double radius);

/// Whether segments [a, b] and [c, d] cross at a point inside both (touching and overlapping do not count).
[[nodiscard]] bool segments_cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                                  const Eigen::Vector2d& d);

/// Whether `p` is inside the polygon (even-odd rule, which is the interior of a simple polygon).
[[nodiscard]] bool polygon_contains(const std::vector<Eigen::Vector2d>& vertices, const Eigen::Vector2d& p);

/// Signed distance from `p` to a simple polygon: the distance to its nearest edge, negative inside.
[[nodiscard]] double polygon_signed_distance(const std::vector<Eigen::Vector2d>& vertices, const Eigen::Vector2d& p);

/// Signed distance from `p` to an obstacle.
[[nodiscard]] double obstacle_signed_distance(const Obstacle& obstacle, const Eigen::Vector2d& p);

/// Signed distance from `p` to the arena's walls: inside, the distance to the nearest wall; outside,
/// minus the distance back to the arena.
[[nodiscard]] double arena_signed_distance(const Arena& arena, const Eigen::Vector2d& p);

/// Two edges of a polygon that cross or touch, edge i running from vertex i to vertex i + 1 (mod n).
struct EdgeCrossing {
  std::size_t first{0};
  std::size_t second{0};
};

/// The first pair of edges (in order of `first`, then `second`) that meet anywhere but at the vertex two
/// neighbouring edges share, or none for a simple polygon. O(n²), n ≤ kMaxPolygonVertices. A polygon
/// without area (collinear vertices) folds back on itself, so it is refused here too.
[[nodiscard]] std::optional<EdgeCrossing> polygon_self_intersection(const std::vector<Eigen::Vector2d>& vertices);

/// What a distance query found: the signed distance and to what.
struct ObstacleDistance {
  static constexpr std::size_t kArena = static_cast<std::size_t>(-1);  ///< `obstacle` of the arena's walls
  static constexpr std::size_t kNone = static_cast<std::size_t>(-2);   ///< nothing: an open plane
  double distance{0.0};                                                ///< m, signed; +infinity for kNone
  std::size_t obstacle{kNone};
};

/// The obstacles in a static uniform grid (each registered in the cells its bounding box overlaps) and the
/// arena: the nearest one to a point and those within a radius, exact, looking at the cells around the
/// point only. Immutable after construction, so that any number of threads may query it.
class ObstacleField {
 public:
  ObstacleField(std::vector<Obstacle> obstacles, std::optional<Arena> arena);

  [[nodiscard]] bool empty() const noexcept { return obstacles_.empty() && !arena_; }
  [[nodiscard]] const std::vector<Obstacle>& obstacles() const noexcept { return obstacles_; }
  [[nodiscard]] const std::optional<Arena>& arena() const noexcept { return arena_; }

  /// The smallest signed distance from `p` to any obstacle or the arena's walls, and which (of equal
  /// distances, the obstacle listed first, the arena last).
  [[nodiscard]] ObstacleDistance nearest(const Eigen::Vector2d& p) const;
  /// The same among the obstacles alone (kNone when there are none).
  [[nodiscard]] ObstacleDistance nearest_obstacle(const Eigen::Vector2d& p) const;
  /// The obstacles (not the arena) whose signed distance from `p` is at most `radius`, in index order,
  /// into `out` (cleared first).
  void within(const Eigen::Vector2d& p, double radius, std::vector<std::size_t>& out) const;
  /// Signed distance from `p` to obstacle `index`, or to the arena for ObstacleDistance::kArena.
  [[nodiscard]] double distance_to(std::size_t index, const Eigen::Vector2d& p) const;
  /// "rock", "obstacles[3]" or "the arena's wall".
  [[nodiscard]] std::string label(std::size_t index) const;

 private:
  // The grid's column and row of a coordinate, clamped to the grid.
  [[nodiscard]] int column_of(double x) const;
  [[nodiscard]] int row_of(double y) const;
  // The obstacles whose boxes overlap the cells that [lo, hi] overlaps, each once, in index order.
  void candidates(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, std::vector<std::size_t>& out) const;

  std::vector<Obstacle> obstacles_;
  std::optional<Arena> arena_;
  std::vector<Eigen::AlignedBox2d> boxes_;  ///< each obstacle's bounding box
  Eigen::Vector2d origin_{Eigen::Vector2d::Zero()};
  double cell_{1.0};
  int columns_{0};
  int rows_{0};
  std::vector<std::size_t> cell_start_;  ///< CSR: cell c holds cell_items_[cell_start_[c] .. cell_start_[c + 1])
  std::vector<std::size_t> cell_items_;
};

/// One robot's least signed distance to the obstacles over a sequence of positions, and the first where
/// it came closer than a limit. Each position costs the distances to a short list of candidates, those
/// within the nearest one's distance plus a margin at the last rebuild (a Verlet list, as in
/// core/proximity.hpp): while the robot has moved less than half the margin, no other obstacle can be
/// nearer. A position farther from every candidate than the least so far, by more than it moved since its
/// last exact distance, is skipped (a distance changes no faster than the point moves).
class ClearanceWatch {
 public:
  /// `limit`: the distance below which a position breaks the clearance (robot.radius + robot.clearance).
  explicit ClearanceWatch(double limit) : limit_(limit) {}

  /// The next position; returns its exact distance, or none when it was skipped (it is then farther than
  /// both the least so far and the limit).
  std::optional<ObstacleDistance> add(const ObstacleField& field, double t, const Eigen::Vector2d& p);

  struct Record {
    double time_s{0.0};
    Eigen::Vector2d position{Eigen::Vector2d::Zero()};
    ObstacleDistance nearest;  ///< signed distance from the robot's centre, and to what
  };
  /// The least distance so far (of equal ones, the first); none before the first position.
  [[nodiscard]] const std::optional<Record>& least() const noexcept { return least_; }
  /// The first position closer than the limit; none while every one kept it.
  [[nodiscard]] const std::optional<Record>& first_breach() const noexcept { return breach_; }

 private:
  [[nodiscard]] ObstacleDistance exact(const ObstacleField& field, const Eigen::Vector2d& p);

  double limit_;
  bool built_{false};
  Eigen::Vector2d anchor_{Eigen::Vector2d::Zero()};  ///< where the candidates were listed
  double half_margin_{0.0};
  std::vector<std::size_t> candidates_;
  Eigen::Vector2d last_{Eigen::Vector2d::Zero()};  ///< the last position whose distance was computed
  double last_distance_{0.0};
  std::optional<Record> least_;
  std::optional<Record> breach_;
};

}  // namespace formation
