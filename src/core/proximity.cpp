#include "formation/core/proximity.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <memory>
#include <set>
#include <utility>

#include "formation/core/validation.hpp"

namespace formation {

namespace {

using Points = std::vector<Eigen::Vector2d>;

// Relative slack, far above the few roundings (about 1e-16 each) between a computed distance and the true one,
// so that no pruning test below drops a pair that the hypot expression would keep; it costs a few candidates.
constexpr double kRoundingSlack = 64.0 * std::numeric_limits<double>::epsilon();

// Cell coordinates are clamped to ±2^62: exact in a double, and a neighbour's (±1) cannot overflow int64.
// Clamping never moves two cells further apart, so adjacent cells stay adjacent.
constexpr double kCellLimit = 4611686018427387904.0;

[[nodiscard]] bool is_finite(const Eigen::Vector2d& p) { return std::isfinite(p.x()) && std::isfinite(p.y()); }

[[nodiscard]] double pair_distance(const Points& p, std::size_t a, std::size_t b) {
  return std::hypot(p[a].x() - p[b].x(), p[a].y() - p[b].y());
}

[[nodiscard]] bool cell_less(std::int64_t cx, std::int64_t cy, std::int64_t other_cx, std::int64_t other_cy) {
  return cx < other_cx || (cx == other_cx && cy < other_cy);
}

}  // namespace

double min_pair_distance(const Points& points) {
  std::vector<std::size_t> order;
  order.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (is_finite(points[i])) order.push_back(i);
  }
  std::sort(order.begin(), order.end(), [&](std::size_t i, std::size_t j) { return points[i].x() < points[j].x(); });

  // A distance is at least its |dx| and its |dy|: the window drops the points that are `best` or more behind in x,
  // and the walk along y from the new point stops at `best`, so neither skips a pair that could beat `best`.
  std::set<std::pair<double, std::size_t>> window;  // (y, index)
  double best = std::numeric_limits<double>::infinity();
  const auto reach = [&best] { return best * (1.0 + kRoundingSlack); };
  const auto visit = [&](std::size_t i, std::size_t j) {
    best = std::min(best, pair_distance(points, std::min(i, j), std::max(i, j)));
  };
  std::size_t oldest = 0;
  for (std::size_t k = 0; k < order.size() && best > 0.0; ++k) {
    const std::size_t i = order[k];
    const Eigen::Vector2d& p = points[i];
    for (; oldest < k && !(p.x() - points[order[oldest]].x() <= reach()); ++oldest) {
      window.erase({points[order[oldest]].y(), order[oldest]});
    }
    const auto here = window.emplace(p.y(), i).first;
    for (auto it = here; it != window.begin();) {
      --it;
      if (!(p.y() - it->first <= reach())) break;
      visit(i, it->second);
    }
    for (auto it = std::next(here); it != window.end() && it->first - p.y() <= reach(); ++it) visit(i, it->second);
  }
  return best;
}

namespace detail {

struct PairGrid {
  struct Entry {
    std::int64_t cx{0};
    std::int64_t cy{0};
    std::size_t index{0};
  };
  struct Span {
    std::size_t begin{0};
    std::size_t end{0};
  };
  struct Cell {
    std::size_t begin{0};        ///< its first point in entries
    std::array<Span, 3> rows{};  ///< the entries of cells (cx + d, cy - 1 … cy + 1), d = -1, 0, 1
  };

  std::vector<Entry> entries;  ///< the finite points, sorted by cell, and by index within a cell
  std::vector<Cell> cells;
  std::vector<std::size_t> cell_of;  ///< by point

  void sort_into_cells(const Points& points, double radius);
  void find_pairs(const Points& points, double radius, std::vector<PointPair>& pairs) const;
  [[nodiscard]] std::size_t count_pairs(const Points& points, double radius, std::size_t stop_at) const;
};

void PairGrid::sort_into_cells(const Points& points, double radius) {
  // Cells larger than radius by the rounding of x / cell at the largest coordinate, so that two points within
  // radius always fall in the same or adjacent cells (an infinite cell puts every point in one).
  double largest = 0.0;
  for (const Eigen::Vector2d& p : points) {
    if (is_finite(p)) largest = std::max({largest, std::abs(p.x()), std::abs(p.y())});
  }
  const double cell_size = radius + kRoundingSlack * (radius + largest);
  const auto cell_coordinate = [cell_size](double v) {
    return static_cast<std::int64_t>(std::clamp(std::floor(v / cell_size), -kCellLimit, kCellLimit));
  };

  entries.clear();
  entries.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (is_finite(points[i])) entries.push_back({cell_coordinate(points[i].x()), cell_coordinate(points[i].y()), i});
  }
  std::sort(entries.begin(), entries.end(), [](const Entry& l, const Entry& r) {
    return cell_less(l.cx, l.cy, r.cx, r.cy) || (l.cx == r.cx && l.cy == r.cy && l.index < r.index);
  });
  cells.clear();
  cell_of.resize(points.size());
  for (std::size_t k = 0; k < entries.size(); ++k) {
    if (k == 0 || entries[k - 1].cx != entries[k].cx || entries[k - 1].cy != entries[k].cy) cells.push_back({k, {}});
    cell_of[entries[k].index] = cells.size() - 1;
  }

  // The cells are sorted, so the first cell at or after (cx + d, cy - 1) is found by a cursor per row that
  // only moves forward: O(cells) in all.
  const auto key = [this](std::size_t c) -> const Entry& { return entries[cells[c].begin]; };
  std::array<std::size_t, 3> cursor{};
  for (std::size_t c = 0; c < cells.size(); ++c) {
    for (std::size_t row = 0; row < cursor.size(); ++row) {
      const std::int64_t cx = key(c).cx + static_cast<std::int64_t>(row) - 1;
      std::size_t& first = cursor[row];
      while (first < cells.size() && cell_less(key(first).cx, key(first).cy, cx, key(c).cy - 1)) ++first;
      std::size_t last = first;
      while (last < cells.size() && key(last).cx == cx && key(last).cy <= key(c).cy + 1) ++last;
      cells[c].rows[row] = {first < cells.size() ? cells[first].begin : entries.size(),
                            last < cells.size() ? cells[last].begin : entries.size()};
    }
  }
}

void PairGrid::find_pairs(const Points& points, double radius, std::vector<PointPair>& pairs) const {
  // Point by point, so that the pairs come out sorted by a; each point's own few are then sorted by b.
  // A distance is at least its |dx| and its |dy|: the box test skips hypot for most of the 3 × 3 cells.
  const double reach = radius * (1.0 + kRoundingSlack);
  pairs.clear();
  for (std::size_t a = 0; a < points.size(); ++a) {
    if (!is_finite(points[a])) continue;
    const std::size_t first = pairs.size();
    for (const Span& row : cells[cell_of[a]].rows) {
      for (std::size_t k = row.begin; k < row.end; ++k) {
        const std::size_t b = entries[k].index;
        if (b <= a || std::abs(points[a].x() - points[b].x()) > reach ||
            std::abs(points[a].y() - points[b].y()) > reach) {
          continue;
        }
        const double distance = pair_distance(points, a, b);
        if (distance <= radius) pairs.push_back({a, b, distance});
      }
    }
    std::sort(pairs.begin() + static_cast<std::ptrdiff_t>(first), pairs.end(),
              [](const PointPair& l, const PointPair& r) { return l.b < r.b; });
  }
}

std::size_t PairGrid::count_pairs(const Points& points, double radius, std::size_t stop_at) const {
  // find_pairs' tests, without keeping the pairs.
  const double reach = radius * (1.0 + kRoundingSlack);
  std::size_t count = 0;
  for (std::size_t a = 0; a < points.size() && count < stop_at; ++a) {
    if (!is_finite(points[a])) continue;
    for (const Span& row : cells[cell_of[a]].rows) {
      for (std::size_t k = row.begin; k < row.end && count < stop_at; ++k) {
        const std::size_t b = entries[k].index;
        if (b <= a || std::abs(points[a].x() - points[b].x()) > reach ||
            std::abs(points[a].y() - points[b].y()) > reach) {
          continue;
        }
        if (pair_distance(points, a, b) <= radius) ++count;
      }
    }
  }
  return count;
}

}  // namespace detail

std::size_t count_pairs_within(const Points& points, double radius, std::size_t stop_at) {
  if (!(radius > 0.0) || !std::isfinite(radius)) return 0;
  detail::PairGrid grid;
  grid.sort_into_cells(points, radius);
  return grid.count_pairs(points, radius, stop_at);
}

std::vector<PointPair> pairs_within(const Points& points, double radius) {
  std::vector<PointPair> pairs;
  if (!(radius > 0.0) || !std::isfinite(radius)) return pairs;
  detail::PairGrid grid;
  grid.sort_into_cells(points, radius);
  grid.find_pairs(points, radius, pairs);
  return pairs;
}

NeighborPairs::NeighborPairs(double margin) : margin_(margin), inverse_half_margin_(2.0 / margin) {
  require_positive("NeighborPairs margin", margin);
}

NeighborPairs::~NeighborPairs() = default;
NeighborPairs::NeighborPairs(NeighborPairs&&) noexcept = default;
NeighborPairs& NeighborPairs::operator=(NeighborPairs&&) noexcept = default;

bool NeighborPairs::needs_rebuild(const Points& points, double radius) const {
  if (radius > built_radius_ || points.size() != anchors_.size()) return true;
  for (std::size_t i = 0; i < points.size(); ++i) {
    // In units of margin / 2. A non-finite point is in no pair, wherever it went; a finite point whose anchor
    // was not finite gives NaN or infinity here, and a rebuild.
    const Eigen::Vector2d moved = (points[i] - anchors_[i]) * inverse_half_margin_;
    if (!(moved.squaredNorm() <= 1.0) && is_finite(points[i])) return true;
  }
  return false;
}

void NeighborPairs::rebuild(const Points& points, double radius) {
  // Exact until the next rebuild: each point moves at most margin / 2 from its anchor, so a pair within radius
  // (never above built_radius_) was within built_radius_ + margin here; the slack covers the roundings.
  const double reach = std::min((radius + margin_) * (1.0 + kRoundingSlack), std::numeric_limits<double>::max());
  if (!grid_) grid_ = std::make_unique<detail::PairGrid>();  // none yet, or moved from
  grid_->sort_into_cells(points, reach);
  grid_->find_pairs(points, reach, candidates_);
  anchors_ = points;
  built_radius_ = radius;
  ++rebuilds_;
}

void NeighborPairs::within(const Points& points, double radius, std::vector<PointPair>& out) {
  out.clear();
  if (!(radius >= 0.0) || !std::isfinite(radius)) return;
  if (needs_rebuild(points, radius)) rebuild(points, radius);
  out.reserve(candidates_.size());
  for (const PointPair& candidate : candidates_) {
    const double distance = pair_distance(points, candidate.a, candidate.b);
    if (distance <= radius) out.push_back({candidate.a, candidate.b, distance});
  }
}

}  // namespace formation
