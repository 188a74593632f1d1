#include "formation/planning/obstacles.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>
#include <utility>

#include "formation/core/validation.hpp"
#include "formation/planning/formation_shape.hpp"

namespace formation {

Obstacle Obstacle::circle(Eigen::Vector2d center, double radius, std::string name) {
  Obstacle o;
  o.name = std::move(name);
  o.shape = ObstacleShape::circle;
  o.center = center;
  o.radius = radius;
  return o;
}

Obstacle Obstacle::polygon(std::vector<Eigen::Vector2d> vertices, std::string name) {
  Obstacle o;
  o.name = std::move(name);
  o.shape = ObstacleShape::polygon;
  o.vertices = std::move(vertices);
  return o;
}

std::optional<Arena> ObstacleParams::arena() const {
  if (arena_min.size() != 2 || arena_max.size() != 2) return std::nullopt;
  return Arena{{arena_min[0], arena_min[1]}, {arena_max[0], arena_max[1]}};
}

const std::vector<Key<ObstacleParams>>& ObstacleParams::keys() {
  using P = ObstacleParams;
  static const std::vector<Key<P>> keys{
      list_key<P>("obstacles", "m",
                  "static obstacles: [{circle: {x, y, radius}, name}] or [{polygon: [[x, y], ...], name}]; every robot "
                  "keeps robot.radius + robot.clearance from each",
                  kMaxObstacles,
                  "x, y in " + kCoordinate.text() + "; radius in " + kObstacleRadius.text() + "; a polygon has 3 to " +
                      std::to_string(kMaxPolygonVertices) +
                      " vertices, convex or not, and does not intersect itself; a name (optional) is unique",
                  &P::obstacles),
      list_key<P>("arena.min", "m", "[x, y]: the lower corner of the rectangle the robots stay inside (null: none)", 2,
                  "[x, y] in " + kCoordinate.text() + ", below arena.max; given with arena.max", &P::arena_min),
      list_key<P>("arena.max", "m", "[x, y]: the arena's upper corner (null: none)", 2,
                  "[x, y] in " + kCoordinate.text() + ", above arena.min; given with arena.min", &P::arena_max),
  };
  return keys;
}

void ObstacleParams::validate() const {
  validate_keys(*this, "", keys());
  std::unordered_map<std::string, std::size_t> names;
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    const Obstacle& o = obstacles[i];
    const std::string key = "obstacles[" + std::to_string(i) + "]";
    if (!o.name.empty()) {
      if (!is_robot_name(o.name)) {
        throw ParameterError(key + ".name",
                             "is not a name: an obstacle's name, like a robot's, is a letter, then letters, digits "
                             "or '_', at most 64 characters");
      }
      if (const auto [found, fresh] = names.emplace(o.name, i); !fresh) {
        throw ParameterError(key + ".name",
                             o.name + " is also the name of obstacles[" + std::to_string(found->second) + "]");
      }
    }
    if (o.shape == ObstacleShape::circle) {
      require_within(key + ".circle.x", o.center.x(), kCoordinate, "m");
      require_within(key + ".circle.y", o.center.y(), kCoordinate, "m");
      require_within(key + ".circle.radius", o.radius, kObstacleRadius, "m");
      continue;
    }
    const std::string polygon = key + ".polygon";
    if (o.vertices.size() < 3) {
      throw ParameterError(polygon, std::to_string(o.vertices.size()) + " vertices given, a polygon needs at least 3");
    }
    if (o.vertices.size() > kMaxPolygonVertices) {
      throw ParameterError(polygon, list_refusal(o.vertices.size(), kMaxPolygonVertices));
    }
    for (std::size_t j = 0; j < o.vertices.size(); ++j) {
      const std::string vertex = polygon + "[" + std::to_string(j) + "]";
      require_within(vertex + "[0]", o.vertices[j].x(), kCoordinate, "m");
      require_within(vertex + "[1]", o.vertices[j].y(), kCoordinate, "m");
    }
    if (const std::optional<EdgeCrossing> crossing = polygon_self_intersection(o.vertices)) {
      const auto edge = [&](std::size_t e) {
        const Eigen::Vector2d& a = o.vertices[e];
        const Eigen::Vector2d& b = o.vertices[(e + 1) % o.vertices.size()];
        return std::to_string(e) + " ([" + format_value(a.x()) + ", " + format_value(a.y()) + "] to [" +
               format_value(b.x()) + ", " + format_value(b.y()) + "])";
      };
      throw ParameterError(polygon, "edges " + edge(crossing->first) + " and " + edge(crossing->second) +
                                        " meet: a polygon must not intersect itself");
    }
  }
  if (arena_min.empty() != arena_max.empty()) {
    const bool min_given = !arena_min.empty();
    throw ParameterError(min_given ? "arena.max" : "arena.min", std::string("arena.") + (min_given ? "min" : "max") +
                                                                    " is given, so this corner is needed too");
  }
  if (arena_min.empty()) return;
  for (const auto& [corner, name] : {std::pair{&arena_min, "arena.min"}, std::pair{&arena_max, "arena.max"}}) {
    if (corner->size() != 2) throw ParameterError(name, "expected [x, y] in m");
    require_within(std::string(name) + "[0]", (*corner)[0], kCoordinate, "m");
    require_within(std::string(name) + "[1]", (*corner)[1], kCoordinate, "m");
  }
  require_less("arena.min[0]", arena_min[0], "arena.max[0]", arena_max[0]);
  require_less("arena.min[1]", arena_min[1], "arena.max[1]", arena_max[1]);
}

std::string obstacle_label(const std::vector<Obstacle>& obstacles, std::size_t index) {
  if (index < obstacles.size() && !obstacles[index].name.empty()) return obstacles[index].name;
  return "obstacles[" + std::to_string(index) + "]";
}

double segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double length2 = ab.squaredNorm();
  const double u = length2 > 0.0 ? std::clamp((p - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
  return (a + u * ab - p).norm();
}

double circle_signed_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& center, double radius) {
  return (p - center).norm() - radius;
}

bool polygon_contains(const std::vector<Eigen::Vector2d>& vertices, const Eigen::Vector2d& p) {
  bool inside = false;
  const std::size_t n = vertices.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Eigen::Vector2d& a = vertices[i];
    const Eigen::Vector2d& b = vertices[j];
    // The edge straddles the horizontal line through p (half-open, so that a vertex on it counts once).
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

double polygon_signed_distance(const std::vector<Eigen::Vector2d>& vertices, const Eigen::Vector2d& p) {
  // One pass for the nearest edge and the even-odd crossings: the clearance check's inner loop.
  double distance2 = std::numeric_limits<double>::infinity();
  bool inside = false;
  const std::size_t n = vertices.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Eigen::Vector2d& a = vertices[i];
    const Eigen::Vector2d& b = vertices[j];
    const Eigen::Vector2d ab = b - a;
    const double length2 = ab.squaredNorm();
    const double u = length2 > 0.0 ? std::clamp((p - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
    distance2 = std::min(distance2, (a + u * ab - p).squaredNorm());
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x) inside = !inside;
    }
  }
  const double distance = std::sqrt(distance2);
  return inside ? -distance : distance;
}

double obstacle_signed_distance(const Obstacle& obstacle, const Eigen::Vector2d& p) {
  return obstacle.shape == ObstacleShape::circle ? circle_signed_distance(p, obstacle.center, obstacle.radius)
                                                 : polygon_signed_distance(obstacle.vertices, p);
}

double arena_signed_distance(const Arena& arena, const Eigen::Vector2d& p) {
  const Eigen::Vector2d below = arena.min - p;  // > 0 where p is below the lower corner
  const Eigen::Vector2d above = p - arena.max;
  const Eigen::Vector2d out = below.cwiseMax(above).cwiseMax(0.0);
  if (out.x() > 0.0 || out.y() > 0.0) return -out.norm();
  return std::min({-below.x(), -below.y(), -above.x(), -above.y()});
}

namespace {

// The sign of the turn a -> b -> c: > 0 left, < 0 right, 0 collinear.
double orientation(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

// Whether c, collinear with a and b, lies within their bounding box (so on the segment).
bool on_segment(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return std::min(a.x(), b.x()) <= c.x() && c.x() <= std::max(a.x(), b.x()) && std::min(a.y(), b.y()) <= c.y() &&
         c.y() <= std::max(a.y(), b.y());
}

// Whether segments [a, b] and [c, d] share any point (crossing, touching or overlapping).
bool segments_meet(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                   const Eigen::Vector2d& d) {
  if (segments_cross(a, b, c, d)) return true;
  return (orientation(a, b, c) == 0 && on_segment(a, b, c)) || (orientation(a, b, d) == 0 && on_segment(a, b, d)) ||
         (orientation(c, d, a) == 0 && on_segment(c, d, a)) || (orientation(c, d, b) == 0 && on_segment(c, d, b));
}

}  // namespace

bool segments_cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                    const Eigen::Vector2d& d) {
  const double o1 = orientation(a, b, c);
  const double o2 = orientation(a, b, d);
  const double o3 = orientation(c, d, a);
  const double o4 = orientation(c, d, b);
  return ((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0));
}

std::optional<EdgeCrossing> polygon_self_intersection(const std::vector<Eigen::Vector2d>& vertices) {
  const std::size_t n = vertices.size();
  if (n < 3) return std::nullopt;
  const auto from = [&](std::size_t e) -> const Eigen::Vector2d& { return vertices[e]; };
  const auto to = [&](std::size_t e) -> const Eigen::Vector2d& { return vertices[(e + 1) % n]; };
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const bool next = j == i + 1;
      const bool wrap = i == 0 && j == n - 1;
      if (next || wrap) {
        // Neighbours share one vertex; they meet elsewhere only when they fold back along one line (or a
        // vertex repeats), i.e. when the far end of one lies on the other.
        const Eigen::Vector2d& shared = next ? to(i) : from(i);
        const Eigen::Vector2d& far_i = next ? from(i) : to(i);
        const Eigen::Vector2d& far_j = next ? to(j) : from(j);
        const bool degenerate = far_i == shared || far_j == shared;
        const bool folds = (orientation(far_i, shared, far_j) == 0.0) &&
                           (on_segment(shared, far_i, far_j) || on_segment(shared, far_j, far_i));
        if (degenerate || folds) return EdgeCrossing{i, j};
        continue;
      }
      if (segments_meet(from(i), to(i), from(j), to(j))) return EdgeCrossing{i, j};
    }
  }
  return std::nullopt;
}

ObstacleField::ObstacleField(std::vector<Obstacle> obstacles, std::optional<Arena> arena)
    : obstacles_(std::move(obstacles)), arena_(std::move(arena)) {
  if (obstacles_.empty()) return;
  Eigen::AlignedBox2d all;
  boxes_.reserve(obstacles_.size());
  for (const Obstacle& o : obstacles_) {
    Eigen::AlignedBox2d box;
    if (o.shape == ObstacleShape::circle) {
      box.extend(o.center - Eigen::Vector2d::Constant(o.radius));
      box.extend(o.center + Eigen::Vector2d::Constant(o.radius));
    } else {
      for (const Eigen::Vector2d& v : o.vertices) box.extend(v);
    }
    boxes_.push_back(box);
    all.extend(box);
  }
  // About one obstacle per cell, and never more than 4096 cells along a side (a long thin field).
  const Eigen::Vector2d extent = all.sizes();
  const double area = std::max(extent.x(), 1e-6) * std::max(extent.y(), 1e-6);
  cell_ = std::max({std::sqrt(area / static_cast<double>(obstacles_.size())), extent.maxCoeff() / 4096.0, 1e-6});
  origin_ = all.min();
  columns_ = std::max(1, static_cast<int>(std::ceil(extent.x() / cell_)));
  rows_ = std::max(1, static_cast<int>(std::ceil(extent.y() / cell_)));
  const auto cell_range = [&](const Eigen::AlignedBox2d& box, int& x0, int& x1, int& y0, int& y1) {
    x0 = column_of(box.min().x());
    x1 = column_of(box.max().x());
    y0 = row_of(box.min().y());
    y1 = row_of(box.max().y());
  };
  const std::size_t cells = static_cast<std::size_t>(columns_) * static_cast<std::size_t>(rows_);
  cell_start_.assign(cells + 1, 0);
  // Two passes (count, then fill) into one array: compressed rows, in obstacle order within each cell.
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::size_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < obstacles_.size(); ++i) {
      int x0 = 0, x1 = 0, y0 = 0, y1 = 0;
      cell_range(boxes_[i], x0, x1, y0, y1);
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          const std::size_t c =
              static_cast<std::size_t>(y) * static_cast<std::size_t>(columns_) + static_cast<std::size_t>(x);
          if (pass == 0) {
            ++cell_start_[c + 1];
          } else {
            cell_items_[fill[c]++] = i;
          }
        }
      }
    }
    if (pass == 0) {
      for (std::size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
      cell_items_.resize(cell_start_.back());
    }
  }
}

int ObstacleField::column_of(double x) const {
  // Clamped before the conversion, so that a point far outside the grid cannot overflow an int.
  return static_cast<int>(std::clamp(std::floor((x - origin_.x()) / cell_), 0.0, static_cast<double>(columns_ - 1)));
}

int ObstacleField::row_of(double y) const {
  return static_cast<int>(std::clamp(std::floor((y - origin_.y()) / cell_), 0.0, static_cast<double>(rows_ - 1)));
}

void ObstacleField::candidates(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
                               std::vector<std::size_t>& out) const {
  out.clear();
  if (obstacles_.empty()) return;
  const Eigen::Vector2d top =
      origin_ + cell_ * Eigen::Vector2d(static_cast<double>(columns_), static_cast<double>(rows_));
  if (hi.x() < origin_.x() || hi.y() < origin_.y() || lo.x() > top.x() || lo.y() > top.y()) return;
  const int x0 = column_of(lo.x()), x1 = column_of(hi.x()), y0 = row_of(lo.y()), y1 = row_of(hi.y());
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const std::size_t c =
          static_cast<std::size_t>(y) * static_cast<std::size_t>(columns_) + static_cast<std::size_t>(x);
      out.insert(out.end(), cell_items_.begin() + static_cast<std::ptrdiff_t>(cell_start_[c]),
                 cell_items_.begin() + static_cast<std::ptrdiff_t>(cell_start_[c + 1]));
    }
  }
  if (x0 != x1 || y0 != y1) {
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }
}

ObstacleDistance ObstacleField::nearest_obstacle(const Eigen::Vector2d& p) const {
  ObstacleDistance best{std::numeric_limits<double>::infinity(), ObstacleDistance::kNone};
  if (!obstacles_.empty()) {
    // Squares around p, doubling until the nearest obstacle found is nearer than the square's half side:
    // an obstacle whose box misses the square is at least that far.
    const Eigen::Vector2d top =
        origin_ + cell_ * Eigen::Vector2d(static_cast<double>(columns_), static_cast<double>(rows_));
    const Eigen::Vector2d outside = (origin_ - p).cwiseMax(p - top).cwiseMax(0.0);
    double half = outside.maxCoeff() + cell_;
    std::vector<std::size_t> found;
    for (;;) {
      const Eigen::Vector2d lo = p - Eigen::Vector2d::Constant(half);
      const Eigen::Vector2d hi = p + Eigen::Vector2d::Constant(half);
      candidates(lo, hi, found);
      for (const std::size_t i : found) {
        const double d = obstacle_signed_distance(obstacles_[i], p);
        if (d < best.distance || (d == best.distance && i < best.obstacle)) best = {d, i};
      }
      const bool all = (lo.array() <= origin_.array()).all() && (hi.array() >= top.array()).all();
      if (best.distance < half || all) break;
      half *= 2.0;
    }
  }
  return best;
}

ObstacleDistance ObstacleField::nearest(const Eigen::Vector2d& p) const {
  ObstacleDistance best = nearest_obstacle(p);
  if (arena_) {
    const double d = arena_signed_distance(*arena_, p);
    if (d < best.distance) best = {d, ObstacleDistance::kArena};
  }
  return best;
}

void ObstacleField::within(const Eigen::Vector2d& p, double radius, std::vector<std::size_t>& out) const {
  const double reach = std::max(radius, 0.0);
  candidates(p - Eigen::Vector2d::Constant(reach), p + Eigen::Vector2d::Constant(reach), out);
  out.erase(std::remove_if(out.begin(), out.end(),
                           [&](std::size_t i) { return !(obstacle_signed_distance(obstacles_[i], p) <= radius); }),
            out.end());
}

double ObstacleField::distance_to(std::size_t index, const Eigen::Vector2d& p) const {
  if (index == ObstacleDistance::kArena) {
    return arena_ ? arena_signed_distance(*arena_, p) : std::numeric_limits<double>::infinity();
  }
  return index < obstacles_.size() ? obstacle_signed_distance(obstacles_[index], p)
                                   : std::numeric_limits<double>::infinity();
}

std::string ObstacleField::label(std::size_t index) const {
  if (index == ObstacleDistance::kArena) return "the arena's wall";
  return obstacle_label(obstacles_, index);
}

ObstacleDistance ClearanceWatch::exact(const ObstacleField& field, const Eigen::Vector2d& p) {
  if (!built_ || (p - anchor_).norm() > half_margin_) {
    built_ = true;
    anchor_ = p;
    candidates_.clear();
    half_margin_ = std::numeric_limits<double>::infinity();
    if (!field.obstacles().empty()) {
      const double d0 = field.nearest_obstacle(p).distance;
      // At least 2 m (a rebuild every metre or so), wider far from everything: the list stays short there.
      const double margin = std::max(2.0, 0.25 * std::abs(d0));
      field.within(p, d0 + margin, candidates_);
      half_margin_ = 0.5 * margin;
    }
  }
  ObstacleDistance best{std::numeric_limits<double>::infinity(), ObstacleDistance::kNone};
  for (const std::size_t i : candidates_) {
    const double d = field.distance_to(i, p);
    if (d < best.distance) best = {d, i};
  }
  if (field.arena()) {
    const double d = arena_signed_distance(*field.arena(), p);
    if (d < best.distance) best = {d, ObstacleDistance::kArena};
  }
  return best;
}

std::optional<ObstacleDistance> ClearanceWatch::add(const ObstacleField& field, double t, const Eigen::Vector2d& p) {
  if (!p.allFinite() || field.empty()) return std::nullopt;
  if (least_) {
    const double lower = last_distance_ - (p - last_).norm();
    if (lower > std::max(least_->nearest.distance, limit_)) return std::nullopt;
  }
  const ObstacleDistance d = exact(field, p);
  last_ = p;
  last_distance_ = d.distance;
  if (!least_ || d.distance < least_->nearest.distance) least_ = Record{t, p, d};
  if (!breach_ && d.distance < limit_) breach_ = Record{t, p, d};
  return d;
}

}  // namespace formation
