#pragma once
// Pairs of robots closer than a radius, for up to 10^5 robots every time step: a uniform grid finds them in
// O(N log N), and a Verlet list of candidates lets most steps skip the grid (O(N + candidates)).
// A point with a non-finite coordinate is far from everything: it is in no pair.

#include <cstddef>
#include <memory>
#include <vector>

#include <Eigen/Core>

namespace formation {

namespace detail {
struct PairGrid;  // pairs_within's working memory (proximity.cpp)
}  // namespace detail

/// A pair of points and their distance (a < b, indices into the positions).
struct PointPair {
  std::size_t a{0};
  std::size_t b{0};
  double distance{0.0};  ///< std::hypot(p[a].x() - p[b].x(), p[a].y() - p[b].y()), exactly this expression
};

/// The smallest distance between any two of `points` (O(N log N): sort by x, sweep with a window ordered by y),
/// each distance computed as PointPair::distance; +infinity for fewer than two finite points.
[[nodiscard]] double min_pair_distance(const std::vector<Eigen::Vector2d>& points);

/// Every pair of `points` within `radius` (distance <= radius), sorted by (a, b), found in a uniform grid of cells
/// `radius` wide (and a rounding wider, so that no pair at exactly `radius` is missed). O(N log N) plus O(log k)
/// per pair, k the most pairs of one point. radius must be finite and > 0 (else returns empty).
[[nodiscard]] std::vector<PointPair> pairs_within(const std::vector<Eigen::Vector2d>& points, double radius);

/// How many pairs of `points` are within `radius` (the pairs pairs_within finds), counting no further than
/// `stop_at`: O(N log N) plus O(1) per pair counted, so that a budget can be checked without listing
/// pairs that would not fit in it.
[[nodiscard]] std::size_t count_pairs_within(const std::vector<Eigen::Vector2d>& points, double radius,
                                             std::size_t stop_at = static_cast<std::size_t>(-1));

/// Pairs closer than a radius over a sequence of positions that move a little at a time: a list of candidate
/// pairs within radius + margin (a Verlet list) is rebuilt with pairs_within only when some point has moved more
/// than margin / 2 since the last rebuild, when the number of points changes, or when the radius asked for exceeds
/// the radius the list was built for; in between a step costs O(N + candidates).
class NeighborPairs {
 public:
  /// margin: metres of slack; must be finite and > 0 (throws std::invalid_argument naming "margin" otherwise).
  explicit NeighborPairs(double margin);
  ~NeighborPairs();
  NeighborPairs(NeighborPairs&&) noexcept;
  NeighborPairs& operator=(NeighborPairs&&) noexcept;

  /// Every pair with distance <= radius, sorted by (a, b), into `out` (cleared first). A non-finite or negative
  /// radius gives no pairs. Exact: the pairs and distances that checking every pair would give, i.e. those of
  /// pairs_within(points, radius) for radius > 0, and the coincident pairs for radius 0.
  /// Allocates only when the points, the candidates or `out` outgrow what earlier calls needed; throws nothing
  /// but std::bad_alloc.
  void within(const std::vector<Eigen::Vector2d>& points, double radius, std::vector<PointPair>& out);

  /// How many times the candidate list was rebuilt.
  [[nodiscard]] std::size_t rebuilds() const noexcept { return rebuilds_; }

 private:
  [[nodiscard]] bool needs_rebuild(const std::vector<Eigen::Vector2d>& points, double radius) const;
  void rebuild(const std::vector<Eigen::Vector2d>& points, double radius);

  double margin_;
  double inverse_half_margin_;
  double built_radius_{-1.0};               ///< the radius the candidates are for; negative before the first call
  std::vector<Eigen::Vector2d> anchors_;    ///< the points at the last rebuild
  std::vector<PointPair> candidates_;       ///< pairs within built_radius_ + margin at the last rebuild
  std::unique_ptr<detail::PairGrid> grid_;  ///< kept so that a rebuild reuses its memory
  std::size_t rebuilds_{0};
};

}  // namespace formation
