#include "formation/planning/route.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numbers>
#include <numeric>
#include <queue>
#include <unordered_map>
#include <utility>

#include "formation/core/validation.hpp"

namespace formation {

double formation_reach(const std::vector<FollowerSpec>& followers) {
  // formation_followers lists each follower after its parent, so one pass adds up the chains.
  std::unordered_map<std::string, double> reach{{std::string(kLeaderName), 0.0}};
  double farthest = 0.0;
  for (const FollowerSpec& f : followers) {
    const auto parent = reach.find(f.parent);
    const double r = (parent == reach.end() ? 0.0 : parent->second) + f.offset.norm();
    reach[f.name] = r;
    farthest = std::max(farthest, r);
  }
  return farthest;
}

namespace {

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Distance between segments [a, b] and [c, d]: zero where they cross, else the nearest endpoint's.
double segments_distance(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                         const Eigen::Vector2d& d) {
  if (segments_cross(a, b, c, d)) return 0.0;
  return std::min(
      {segment_distance(a, c, d), segment_distance(b, c, d), segment_distance(c, a, b), segment_distance(d, a, b)});
}

// The obstacles as circles and polygon edges in a uniform grid, each registered in every cell its box
// grown by `radius` overlaps: a segment comes within `radius` of a primitive only in a cell it crosses.
class SegmentIndex {
 public:
  SegmentIndex(const std::vector<Obstacle>& obstacles, double radius) : radius_(radius) {
    for (const Obstacle& o : obstacles) {
      if (o.shape == ObstacleShape::circle) {
        items_.push_back({o.center, o.center, o.radius});
      } else {
        for (std::size_t i = 0; i < o.vertices.size(); ++i) {
          items_.push_back({o.vertices[i], o.vertices[(i + 1) % o.vertices.size()], -1.0});
        }
      }
    }
    stamp_.assign(items_.size(), 0);
    if (items_.empty()) return;
    Eigen::AlignedBox2d all;
    std::vector<Eigen::AlignedBox2d> boxes;
    boxes.reserve(items_.size());
    for (const Item& item : items_) {
      const double grow = radius_ + std::max(0.0, item.radius);
      Eigen::AlignedBox2d box(item.a.cwiseMin(item.b), item.a.cwiseMax(item.b));
      box.min().array() -= grow;
      box.max().array() += grow;
      boxes.push_back(box);
      all.extend(box);
    }
    origin_ = all.min();
    const Eigen::Vector2d size = all.sizes().cwiseMax(1e-9);
    // About one primitive per cell; coarser while the registrations would exceed a few per primitive.
    cell_ = std::max(std::sqrt(size.x() * size.y() / static_cast<double>(items_.size())),
                     std::max(size.x(), size.y()) / 4096.0);
    const double budget = 16.0 * static_cast<double>(items_.size()) + 4096.0;
    for (;;) {
      columns_ = static_cast<int>(std::ceil(size.x() / cell_)) + 1;
      rows_ = static_cast<int>(std::ceil(size.y() / cell_)) + 1;
      double registrations = static_cast<double>(columns_) * rows_;
      for (const Eigen::AlignedBox2d& box : boxes) {
        registrations += (std::floor((box.max().x() - origin_.x()) / cell_) -
                          std::floor((box.min().x() - origin_.x()) / cell_) + 1.0) *
                         (std::floor((box.max().y() - origin_.y()) / cell_) -
                          std::floor((box.min().y() - origin_.y()) / cell_) + 1.0);
      }
      if (registrations <= budget) break;
      cell_ *= 2.0;
    }
    const auto cells = static_cast<std::size_t>(columns_) * static_cast<std::size_t>(rows_);
    std::vector<std::size_t> count(cells + 1, 0);
    const auto each_cell = [&](const Eigen::AlignedBox2d& box, auto&& visit) {
      for (int c = column(box.min().x()); c <= column(box.max().x()); ++c) {
        for (int r = row(box.min().y()); r <= row(box.max().y()); ++r) visit(cell_index(c, r));
      }
    };
    for (const Eigen::AlignedBox2d& box : boxes) each_cell(box, [&](std::size_t k) { ++count[k + 1]; });
    std::partial_sum(count.begin(), count.end(), count.begin());
    start_ = count;
    members_.resize(start_.back());
    for (std::size_t i = 0; i < boxes.size(); ++i) {
      each_cell(boxes[i], [&](std::size_t k) { members_[count[k]++] = i; });
    }
  }

  // Whether [a, b] keeps at least the index's radius from every primitive.
  [[nodiscard]] bool clear(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
    if (items_.empty()) return true;
    ++epoch_;
    const double x0 = std::min(a.x(), b.x());
    const double x1 = std::max(a.x(), b.x());
    const double top = origin_.y() + rows_ * cell_;
    for (int c = column(x0); c <= column(x1); ++c) {
      // The part of the segment over this column, and the rows it spans there.
      const double lo = std::max(x0, origin_.x() + c * cell_);
      const double hi = std::min(x1, origin_.x() + (c + 1) * cell_);
      if (lo > hi) continue;
      double y0 = std::min(a.y(), b.y());
      double y1 = std::max(a.y(), b.y());
      if (b.x() != a.x()) {
        const double ya = a.y() + (lo - a.x()) * (b.y() - a.y()) / (b.x() - a.x());
        const double yb = a.y() + (hi - a.x()) * (b.y() - a.y()) / (b.x() - a.x());
        y0 = std::max(y0, std::min(ya, yb));
        y1 = std::min(y1, std::max(ya, yb));
      }
      if (y1 < origin_.y() || y0 > top) continue;
      for (int r = row(y0); r <= row(y1); ++r) {
        const std::size_t k = cell_index(c, r);
        for (std::size_t m = start_[k]; m < start_[k + 1]; ++m) {
          const std::size_t i = members_[m];
          if (stamp_[i] == epoch_) continue;
          stamp_[i] = epoch_;
          const Item& item = items_[i];
          const double d = item.radius >= 0.0 ? segment_distance(item.a, a, b) - item.radius
                                              : segments_distance(a, b, item.a, item.b);
          if (d < radius_) return false;
        }
      }
    }
    return true;
  }

 private:
  struct Item {
    Eigen::Vector2d a;
    Eigen::Vector2d b;
    double radius;  // a circle's (a = b its centre); negative for an edge from a to b
  };
  [[nodiscard]] int column(double x) const {
    return std::clamp(static_cast<int>(std::floor((x - origin_.x()) / cell_)), 0, columns_ - 1);
  }
  [[nodiscard]] int row(double y) const {
    return std::clamp(static_cast<int>(std::floor((y - origin_.y()) / cell_)), 0, rows_ - 1);
  }
  [[nodiscard]] std::size_t cell_index(int c, int r) const {
    return static_cast<std::size_t>(r) * static_cast<std::size_t>(columns_) + static_cast<std::size_t>(c);
  }

  double radius_;
  std::vector<Item> items_;
  Eigen::Vector2d origin_{Eigen::Vector2d::Zero()};
  double cell_{1.0};
  int columns_{1};
  int rows_{1};
  std::vector<std::size_t> start_;
  std::vector<std::size_t> members_;
  mutable std::vector<std::uint32_t> stamp_;
  mutable std::uint32_t epoch_{0};
};

// A node of the visibility graph: a corner of the ring circumscribing an obstacle grown by the radius,
// with its neighbours on the ring (for the tangency test), or an end of the search (no ring).
struct Node {
  Eigen::Vector2d p;
  std::size_t prev{kNoRing};
  std::size_t next{kNoRing};
  static constexpr std::size_t kNoRing = static_cast<std::size_t>(-1);
};

// The rings' corners of every obstacle grown by `radius`: around each convex corner of a polygon (taken
// counter-clockwise) and around each circle, corners every kRouteRingStep or less at radius/cos(step/2),
// so that the ring's edges are tangent to the grown shape and lie outside it.
std::vector<Node> ring_nodes(const std::vector<Obstacle>& obstacles, double grown) {
  // A hair beyond the grown shape, so that the ring's own edges, tangent to it, pass the exact test.
  const double radius = grown * (1.0 + 1e-9) + 1e-12;
  std::vector<Node> nodes;
  for (const Obstacle& o : obstacles) {
    const std::size_t first = nodes.size();
    if (o.shape == ObstacleShape::circle) {
      constexpr int kSteps = 24;  // 2π / kRouteRingStep
      const double step = 2.0 * std::numbers::pi / kSteps;
      const double distance = (o.radius + radius) / std::cos(0.5 * step);
      for (int j = 0; j < kSteps; ++j) {
        const double angle = (j + 0.5) * step;
        nodes.push_back({o.center + distance * Eigen::Vector2d(std::cos(angle), std::sin(angle))});
      }
    } else {
      std::vector<Eigen::Vector2d> v = o.vertices;
      double area = 0.0;
      for (std::size_t i = 0; i < v.size(); ++i) area += cross2(v[i], v[(i + 1) % v.size()]);
      if (area < 0.0) std::reverse(v.begin(), v.end());
      const std::size_t n = v.size();
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector2d in = (v[i] - v[(i + n - 1) % n]).normalized();
        const Eigen::Vector2d out = (v[(i + 1) % n] - v[i]).normalized();
        const double exterior = std::atan2(cross2(in, out), in.dot(out));
        if (exterior <= 0.0) continue;  // a reflex corner: the grown shape has no corner to go round there
        const int steps = std::max(1, static_cast<int>(std::ceil(exterior / kRouteRingStep - 1e-9)));
        const double step = exterior / steps;
        const double normal = std::atan2(-in.x(), in.y());  // outward: the incoming edge's right side
        const double distance = radius / std::cos(0.5 * step);
        for (int j = 0; j < steps; ++j) {
          const double angle = normal + (j + 0.5) * step;
          nodes.push_back({v[i] + distance * Eigen::Vector2d(std::cos(angle), std::sin(angle))});
        }
      }
    }
    const std::size_t count = nodes.size() - first;
    for (std::size_t k = 0; k < count; ++k) {
      nodes[first + k].prev = first + (k + count - 1) % count;
      nodes[first + k].next = first + (k + 1) % count;
    }
  }
  return nodes;
}

// Whether the edge from node u toward w is tangent to u's ring: both of u's ring neighbours on one side
// (a shortest path only bends round an obstacle, never into it).
bool tangent_at(const std::vector<Node>& nodes, std::size_t u, const Eigen::Vector2d& w) {
  const Node& node = nodes[u];
  if (node.prev == Node::kNoRing) return true;
  const Eigen::Vector2d d = w - node.p;
  const double a = cross2(d, nodes[node.prev].p - node.p);
  const double b = cross2(d, nodes[node.next].p - node.p);
  return !((a > 0.0 && b < 0.0) || (a < 0.0 && b > 0.0));
}

bool point_clear(const ObstacleField& field, const Eigen::Vector2d& p, double radius) {
  return field.nearest(p).distance >= radius;
}

}  // namespace

std::vector<Eigen::Vector2d> shortest_clear_polyline(const ObstacleField& field, const Eigen::Vector2d& from,
                                                     const Eigen::Vector2d& to, double radius) {
  if (!point_clear(field, from, radius) || !point_clear(field, to, radius)) return {};
  const SegmentIndex index(field.obstacles(), radius);
  if (index.clear(from, to)) return {from, to};
  std::vector<Node> nodes = ring_nodes(field.obstacles(), radius);
  std::vector<bool> usable(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i) usable[i] = point_clear(field, nodes[i].p, radius);
  const std::size_t source = nodes.size();
  const std::size_t target = nodes.size() + 1;
  nodes.push_back({from});
  nodes.push_back({to});
  usable.push_back(true);
  usable.push_back(true);
  std::vector<std::size_t> open_nodes;  // the usable ones not yet closed
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    if (usable[i] && i != source) open_nodes.push_back(i);
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> g(nodes.size(), kInf);
  std::vector<std::size_t> parent(nodes.size(), Node::kNoRing);
  std::vector<bool> closed(nodes.size(), false);
  using Entry = std::pair<double, std::size_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue;
  g[source] = 0.0;
  queue.emplace((to - from).norm(), source);
  while (!queue.empty()) {
    const auto [f, u] = queue.top();
    queue.pop();
    if (closed[u]) continue;
    closed[u] = true;
    if (u == target) break;
    const Eigen::Vector2d pu = nodes[u].p;
    // Every node still open is a candidate: cheap tests first (a shorter way, tangency), the segment last.
    std::size_t kept = 0;
    for (const std::size_t v : open_nodes) {
      if (closed[v]) continue;
      open_nodes[kept++] = v;
      const Eigen::Vector2d& pv = nodes[v].p;
      const double through = g[u] + (pv - pu).norm();
      if (!(through < g[v])) continue;
      if (!tangent_at(nodes, v, pu) || !tangent_at(nodes, u, pv)) continue;
      if (!index.clear(pu, pv)) continue;
      g[v] = through;
      parent[v] = u;
      queue.emplace(through + (to - pv).norm(), v);
    }
    open_nodes.resize(kept);
  }
  if (!closed[target]) return {};
  std::vector<Eigen::Vector2d> polyline;
  for (std::size_t at = target; at != Node::kNoRing; at = parent[at]) polyline.push_back(nodes[at].p);
  std::reverse(polyline.begin(), polyline.end());
  return polyline;
}

namespace {

std::string point_text(const Eigen::Vector2d& p) {
  return "[" + format_value(p.x()) + ", " + format_value(p.y()) + "]";
}

// Exact distance between two obstacles (zero where they overlap).
double obstacle_gap(const Obstacle& a, const Obstacle& b) {
  if (a.shape == ObstacleShape::circle && b.shape == ObstacleShape::circle) {
    return std::max(0.0, (a.center - b.center).norm() - a.radius - b.radius);
  }
  if (a.shape == ObstacleShape::circle || b.shape == ObstacleShape::circle) {
    const Obstacle& circle = a.shape == ObstacleShape::circle ? a : b;
    const Obstacle& polygon = a.shape == ObstacleShape::circle ? b : a;
    return std::max(0.0, polygon_signed_distance(polygon.vertices, circle.center) - circle.radius);
  }
  if (polygon_contains(a.vertices, b.vertices[0]) || polygon_contains(b.vertices, a.vertices[0])) return 0.0;
  double gap = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < a.vertices.size(); ++i) {
    for (std::size_t j = 0; j < b.vertices.size(); ++j) {
      gap = std::min(gap, segments_distance(a.vertices[i], a.vertices[(i + 1) % a.vertices.size()], b.vertices[j],
                                            b.vertices[(j + 1) % b.vertices.size()]));
    }
  }
  return gap;
}

// Distance from an obstacle to the arena's walls (zero where it reaches them or beyond).
double wall_gap(const Arena& arena, const Obstacle& o) {
  if (o.shape == ObstacleShape::circle) return std::max(0.0, arena_signed_distance(arena, o.center) - o.radius);
  double gap = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& v : o.vertices) gap = std::min(gap, arena_signed_distance(arena, v));
  return std::max(0.0, gap);
}

Eigen::AlignedBox2d obstacle_box(const Obstacle& o) {
  if (o.shape == ObstacleShape::circle) {
    return {o.center - Eigen::Vector2d::Constant(o.radius), o.center + Eigen::Vector2d::Constant(o.radius)};
  }
  Eigen::AlignedBox2d box;
  for (const Eigen::Vector2d& v : o.vertices) box.extend(v);
  return box;
}

// The obstacles joined to `seeds` by gaps narrower than `width` (each gap a passage the formation cannot
// take), as labels in index order, "the arena's wall" last when they reach it.
std::vector<std::string> closing_obstacles(const ObstacleField& field, const std::vector<std::size_t>& seeds,
                                           double width) {
  const std::vector<Obstacle>& obstacles = field.obstacles();
  std::vector<Eigen::AlignedBox2d> boxes;
  for (const Obstacle& o : obstacles) boxes.push_back(obstacle_box(o));
  std::vector<bool> reached(obstacles.size(), false);
  std::vector<std::size_t> stack;
  bool wall = false;
  for (const std::size_t s : seeds) {
    if (s == ObstacleDistance::kArena) {
      wall = true;
      for (std::size_t i = 0; i < obstacles.size(); ++i) {
        if (!reached[i] && wall_gap(*field.arena(), obstacles[i]) < width) {
          reached[i] = true;
          stack.push_back(i);
        }
      }
    } else if (s < obstacles.size() && !reached[s]) {
      reached[s] = true;
      stack.push_back(s);
    }
  }
  while (!stack.empty()) {
    const std::size_t i = stack.back();
    stack.pop_back();
    if (field.arena() && !wall && wall_gap(*field.arena(), obstacles[i]) < width) wall = true;
    Eigen::AlignedBox2d grown = boxes[i];
    grown.min().array() -= width;
    grown.max().array() += width;
    for (std::size_t j = 0; j < obstacles.size(); ++j) {
      if (reached[j] || !grown.intersects(boxes[j])) continue;
      if (obstacle_gap(obstacles[i], obstacles[j]) < width) {
        reached[j] = true;
        stack.push_back(j);
      }
    }
  }
  std::vector<std::string> labels;
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    if (reached[i]) labels.push_back(field.label(i));
  }
  if (wall) labels.push_back(field.label(ObstacleDistance::kArena));
  return labels;
}

std::string list_text(const std::vector<std::string>& labels) {
  constexpr std::size_t kShown = 8;
  std::string text;
  for (std::size_t i = 0; i < labels.size() && i < kShown; ++i) {
    if (i > 0) text += i + 1 == labels.size() ? " and " : ", ";
    text += labels[i];
  }
  if (labels.size() > kShown) text += " and " + std::to_string(labels.size() - kShown) + " more";
  return text;
}

// Why no route joins `from` and `to` at `radius`: the widest radius that still finds one (bisection), the
// passage that limits it, and the obstacles that close the way at `radius`.
void explain_blocked(const ObstacleField& field, const Eigen::Vector2d& from, const Eigen::Vector2d& to, double radius,
                     Route& route) {
  double low = 0.0;
  double high = radius;
  std::vector<Eigen::Vector2d> best;
  constexpr int kBisections = 14;  // radius / 2^14: a width to about 0.01%
  for (int i = 0; i < kBisections; ++i) {
    const double mid = 0.5 * (low + high);
    std::vector<Eigen::Vector2d> polyline = shortest_clear_polyline(field, from, to, mid);
    if (polyline.empty()) {
      high = mid;
    } else {
      low = mid;
      best = std::move(polyline);
    }
  }
  std::vector<std::size_t> seeds;
  if (!best.empty()) {
    // The widest way touches an obstacle at every corner; it is squeezed where an obstacle on another side
    // is near too: the sample with the least sum of distances to its nearest obstacle and the next one.
    double least = 2.0 * radius;
    std::vector<std::size_t> near;
    std::optional<RoutePassage> passage;
    for (std::size_t k = 1; k < best.size(); ++k) {
      const double length = (best[k] - best[k - 1]).norm();
      const int steps = std::clamp(static_cast<int>(std::ceil(length / std::max(low, 1e-3) * 8.0)), 1, 4096);
      for (int j = 0; j <= steps; ++j) {
        const Eigen::Vector2d p = best[k - 1] + (best[k] - best[k - 1]) * (static_cast<double>(j) / steps);
        const ObstacleDistance first = field.nearest(p);
        std::size_t second = ObstacleDistance::kNone;
        double second_distance = least - first.distance;
        field.within(p, second_distance, near);
        if (field.arena()) near.push_back(ObstacleDistance::kArena);
        for (const std::size_t index : near) {
          if (index == first.obstacle) continue;
          const double d = field.distance_to(index, p);
          if (d < second_distance) {
            second_distance = d;
            second = index;
          }
        }
        if (second == ObstacleDistance::kNone) continue;
        least = first.distance + second_distance;
        passage = RoutePassage{least, p, field.label(first.obstacle), field.label(second)};
        seeds = {first.obstacle, second};
      }
    }
    if (passage) {
      // The passage's width: the exact distance between its two sides.
      const std::size_t a = seeds[0];
      const std::size_t b = seeds[1];
      if (a != ObstacleDistance::kArena && b != ObstacleDistance::kArena) {
        passage->width_m = obstacle_gap(field.obstacles()[a], field.obstacles()[b]);
      } else {
        passage->width_m = wall_gap(*field.arena(), field.obstacles()[a == ObstacleDistance::kArena ? b : a]);
      }
      route.passage = passage;
    }
  }
  if (seeds.empty()) seeds = {field.nearest(from).obstacle, field.nearest(to).obstacle};
  route.blocking = closing_obstacles(field, seeds, 2.0 * radius);
  route.reason = "no route from " + point_text(from) + " to " + point_text(to) + " keeps the formation's footprint " +
                 format_value(route.footprint_m) + " m (+ a margin of " + format_value(route.margin_m) +
                 " m) from every obstacle: it needs passages " + format_value(2.0 * radius) + " m wide";
  if (route.passage) {
    route.reason += "; the narrowest passage of the widest way is " + format_value(route.passage->width_m) +
                    " m, between " + route.passage->a + " and " + route.passage->b + " near " +
                    point_text(route.passage->at);
  } else {
    route.reason += "; there is no way through at all";
  }
  if (!route.blocking.empty()) route.reason += "; closed by " + list_text(route.blocking);
}

// The leg's samples every `spacing` or closer (by its control points' length), whether each keeps `limit`
// plus half the widest step between two samples from every obstacle and the arena's walls.
bool leg_clear(const ObstacleField& field, const PolynomialSegment& leg, double limit, double spacing) {
  constexpr int kRough = 32;
  double length = 0.0;
  Eigen::Vector2d before = leg.derivative(0.0, 0);
  for (int j = 1; j <= kRough; ++j) {
    const Eigen::Vector2d p = leg.derivative(static_cast<double>(j) / kRough, 0);
    length += (p - before).norm();
    before = p;
  }
  constexpr double kMaxSamples = 1e5;
  const int samples = static_cast<int>(std::clamp(std::ceil(2.0 * length / spacing), 8.0, kMaxSamples));
  std::vector<Eigen::Vector2d> points;
  points.reserve(static_cast<std::size_t>(samples) + 1);
  double step = 0.0;
  for (int j = 0; j <= samples; ++j) {
    points.push_back(leg.derivative(static_cast<double>(j) / samples, 0));
    if (j > 0) step = std::max(step, (points[j] - points[j - 1]).norm());
  }
  for (const Eigen::Vector2d& p : points) {
    if (field.nearest(p).distance < limit + 0.5 * step) return false;
  }
  return true;
}

double heading_of(const Eigen::Vector2d& d) { return std::atan2(d.y(), d.x()); }

// A quintic Hermite leg from `a` to `b` with the given headings and curvatures at both ends (so that
// consecutive legs join with continuous curvature), both tangent lengths the chord's.
PolynomialSegment g2_leg(const Pose2& a, double curvature_a, const Pose2& b, double curvature_b) {
  const Eigen::Vector2d p0(a.x, a.y);
  const Eigen::Vector2d p1(b.x, b.y);
  const double length = (p1 - p0).norm();
  const Eigen::Vector2d t0(std::cos(a.heading), std::sin(a.heading));
  const Eigen::Vector2d t1(std::cos(b.heading), std::sin(b.heading));
  const Eigen::Vector2d v0 = length * t0;
  const Eigen::Vector2d v1 = length * t1;
  const Eigen::Vector2d a0 = length * length * curvature_a * Eigen::Vector2d(-t0.y(), t0.x());
  const Eigen::Vector2d a1 = length * length * curvature_b * Eigen::Vector2d(-t1.y(), t1.x());
  PolynomialSegment leg;
  auto& c = leg.coefficients;
  c[0] = p0;
  c[1] = v0;
  c[2] = 0.5 * a0;
  c[3] = -10.0 * p0 - 6.0 * v0 - 1.5 * a0 + 0.5 * a1 - 4.0 * v1 + 10.0 * p1;
  c[4] = 15.0 * p0 + 8.0 * v0 + 1.5 * a0 - a1 + 7.0 * v1 - 15.0 * p1;
  c[5] = -6.0 * p0 - 3.0 * v0 - 0.5 * a0 + 0.5 * a1 - 3.0 * v1 + 6.0 * p1;
  return leg;
}

// The signed curvature of the circle through three points (Menger's), positive for a left turn.
double menger_curvature(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  const double product = (b - a).norm() * (c - b).norm() * (c - a).norm();
  return product > 0.0 ? 2.0 * cross2(b - a, c - b) / product : 0.0;
}

}  // namespace

Route find_route(const ObstacleField& field, const Pose2& start, const std::vector<Waypoint>& via, const Pose2& goal,
                 double footprint_radius) {
  Route route;
  route.footprint_m = footprint_radius;
  route.margin_m = kRouteMargin * footprint_radius;
  std::size_t vertices = 0;
  for (const Obstacle& o : field.obstacles()) vertices += o.vertices.size();
  if (field.obstacles().size() > kMaxRouteObstacles || vertices > kMaxRouteVertices) {
    route.status = RouteStatus::too_large;
    route.reason = "searches among at most " + std::to_string(kMaxRouteObstacles) + " obstacles with at most " +
                   std::to_string(kMaxRouteVertices) + " polygon vertices in all; the scenario has " +
                   std::to_string(field.obstacles().size()) + " with " + std::to_string(vertices);
    return route;
  }
  const double radius = footprint_radius + route.margin_m;
  // The points the route must pass, and the headings given for them.
  std::vector<Eigen::Vector2d> points{{start.x, start.y}};
  std::vector<std::optional<double>> headings{start.heading};
  for (const Waypoint& w : via) {
    points.emplace_back(w.x, w.y);
    headings.push_back(w.heading);
  }
  points.emplace_back(goal.x, goal.y);
  headings.emplace_back(goal.heading);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const ObstacleDistance nearest = field.nearest(points[i]);
    if (nearest.distance < radius) {
      const std::string what = i == 0                   ? "the start"
                               : i + 1 == points.size() ? "the goal"
                                                        : "leader.waypoints[" + std::to_string(i - 1) + "]";
      route.status = RouteStatus::end_blocked;
      route.reason = what + " " + point_text(points[i]) + " is " + format_value(nearest.distance) + " m from " +
                     field.label(nearest.obstacle) + ": the formation's footprint needs " +
                     format_value(footprint_radius) + " m (+ a margin of " + format_value(route.margin_m) +
                     " m) around the leader";
      return route;
    }
  }
  // The polyline through every given point, each stretch the shortest clear one.
  std::vector<Eigen::Vector2d> corners{points.front()};
  std::vector<std::optional<double>> corner_headings{headings.front()};
  std::vector<bool> given{true};  // the start, the goal and the waypoints: no curvature of their own
  for (std::size_t i = 1; i < points.size(); ++i) {
    if ((points[i] - points[i - 1]).norm() < 1e-9) continue;
    const std::vector<Eigen::Vector2d> stretch = shortest_clear_polyline(field, points[i - 1], points[i], radius);
    if (stretch.empty()) {
      route.status = RouteStatus::blocked;
      explain_blocked(field, points[i - 1], points[i], radius, route);
      return route;
    }
    for (std::size_t k = 1; k < stretch.size(); ++k) {
      corners.push_back(stretch[k]);
      corner_headings.push_back(k + 1 == stretch.size() ? headings[i] : std::nullopt);
      given.push_back(k + 1 == stretch.size());
    }
  }
  route.polyline = corners;
  // Headings along the bisector of each corner's two segments where none is given.
  for (std::size_t k = 1; k + 1 < corners.size(); ++k) {
    if (corner_headings[k]) continue;
    const Eigen::Vector2d in = (corners[k] - corners[k - 1]).normalized();
    const Eigen::Vector2d out = (corners[k + 1] - corners[k]).normalized();
    const Eigen::Vector2d bisector = in + out;
    corner_headings[k] = heading_of(bisector.norm() > 1e-9 ? bisector : out);
  }
  // Curvatures: the circle through each corner and its neighbours (1/ρ round a ring, little at a lone
  // corner between long segments), none at the ends and at the given points.
  std::vector<double> curvatures(corners.size(), 0.0);
  for (std::size_t k = 1; k + 1 < corners.size(); ++k) {
    if (!given[k]) curvatures[k] = menger_curvature(corners[k - 1], corners[k], corners[k + 1]);
  }
  // Repair: halve every leg that comes closer than the footprint, until none does. A leg's check is kept
  // until it is split; each half is a piece of the clear polyline (its midpoint straight, headed along
  // it), so the legs close in on the polyline.
  const double spacing = std::max(0.5 * route.margin_m, 1e-4);
  std::vector<int> clear(corners.size() - 1, -1);  // per leg: -1 unknown, 0 too close, 1 clear
  const auto leg_at = [&](std::size_t k) {
    return g2_leg({corners[k - 1].x(), corners[k - 1].y(), *corner_headings[k - 1]}, curvatures[k - 1],
                  {corners[k].x(), corners[k].y(), *corner_headings[k]}, curvatures[k]);
  };
  for (int round = 0;; ++round) {
    bool any = false;
    for (std::size_t k = 1; k < corners.size(); ++k) {
      if (clear[k - 1] < 0) clear[k - 1] = leg_clear(field, leg_at(k), footprint_radius, spacing) ? 1 : 0;
      any = any || clear[k - 1] == 0;
    }
    if (!any) {
      route.repairs = round;
      for (std::size_t k = 1; k + 1 < corners.size(); ++k) {
        route.waypoints.push_back({corners[k].x(), corners[k].y(), corner_headings[k]});
      }
      for (std::size_t k = 1; k < corners.size(); ++k) route.legs.push_back(leg_at(k));
      return route;
    }
    if (round == kMaxRouteRepairs) {
      route.status = RouteStatus::unsmoothed;
      route.reason = "the route's legs still come closer than the formation's footprint " +
                     format_value(footprint_radius) + " m to an obstacle after " + std::to_string(kMaxRouteRepairs) +
                     " rounds of repair; give leader.waypoints to lead it";
      return route;
    }
    std::vector<Eigen::Vector2d> next_corners{corners.front()};
    std::vector<std::optional<double>> next_headings{corner_headings.front()};
    std::vector<double> next_curvatures{curvatures.front()};
    std::vector<int> next_clear;
    for (std::size_t k = 1; k < corners.size(); ++k) {
      if (clear[k - 1] == 0) {
        next_corners.push_back(0.5 * (corners[k - 1] + corners[k]));
        next_headings.emplace_back(heading_of(corners[k] - corners[k - 1]));
        next_curvatures.push_back(0.0);
        next_clear.insert(next_clear.end(), {-1, -1});
      } else {
        next_clear.push_back(clear[k - 1]);
      }
      next_corners.push_back(corners[k]);
      next_headings.push_back(corner_headings[k]);
      next_curvatures.push_back(curvatures[k]);
    }
    corners = std::move(next_corners);
    corner_headings = std::move(next_headings);
    curvatures = std::move(next_curvatures);
    clear = std::move(next_clear);
  }
}

double footprint_radius(const PlanningParams& params) {
  return formation_reach(formation_followers(params.formation)) + params.robot.radius + params.robot.clearance;
}

Route plan_route(const PlanningParams& params) {
  const ObstacleField field(params.obstacles.obstacles, params.obstacles.arena());
  return find_route(field, params.leader.start, params.leader.waypoints, params.leader.goal, footprint_radius(params));
}

Path leader_path(const PlanningParams& params) {
  const LeaderParams& leader = params.leader;
  if (leader.path == PathKind::cubic) return make_cubic_path(leader.start, leader.goal);
  if (leader.path != PathKind::automatic) return make_route(leader.path, leader.start, leader.waypoints, leader.goal);
  const Route route = plan_route(params);
  if (route.status != RouteStatus::found) throw ParameterError("leader.path", "auto: " + route.reason);
  return Path(PathKind::quintic, route.legs);
}

}  // namespace formation
