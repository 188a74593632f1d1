// Obstacles (planning/obstacles.hpp): the signed distances against dense sampling of the boundaries and an
// angle-sum inside test, the simplicity check against a parametric segment intersection, the grid's
// nearest and within queries and the clearance watch against every obstacle, and a plan's clearances and
// refusals against every obstacle at every sample, on seeded random fields.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "formation/planning/obstacles.hpp"
#include "formation/planning/plan.hpp"
#include "support/expect_parameter_error.hpp"

namespace formation {
namespace {

using test_support::expect_parameter_message;
using V = Eigen::Vector2d;

// A star-shaped polygon around `center` (simple by construction): vertices at increasing angles.
std::vector<V> star_polygon(std::mt19937_64& rng, const V& center, double size, std::size_t n) {
  std::uniform_real_distribution<double> radius(0.3 * size, size);
  std::uniform_real_distribution<double> jitter(0.1, 0.9);
  std::vector<V> vertices;
  for (std::size_t i = 0; i < n; ++i) {
    const double angle = 2.0 * std::numbers::pi * (static_cast<double>(i) + jitter(rng)) / static_cast<double>(n);
    const double r = radius(rng);
    vertices.push_back(center + r * V(std::cos(angle), std::sin(angle)));
  }
  return vertices;
}

// Inside by the winding number, from the sum of the angles the edges subtend at p.
bool inside_by_angles(const std::vector<V>& vertices, const V& p) {
  double total = 0.0;
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    const V a = vertices[i] - p;
    const V b = vertices[(i + 1) % vertices.size()] - p;
    total += std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b));
  }
  return std::abs(total) > std::numbers::pi;
}

// The distance to a closed polyline by points every `step` along it: within step / 2 of the true distance.
double sampled_distance(const std::vector<V>& ring, const V& p, double step) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const V a = ring[i];
    const V b = ring[(i + 1) % ring.size()];
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
    for (int k = 0; k <= n; ++k) best = std::min(best, (a + (b - a) * (static_cast<double>(k) / n) - p).norm());
  }
  return best;
}

TEST(ObstacleGeometry, PolygonSignedDistanceMatchesDenseSamplingAndTheWindingNumber) {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> coordinate(-12.0, 12.0);
  constexpr double kStep = 1e-3;
  int inside = 0;
  for (int polygon = 0; polygon < 40; ++polygon) {
    const std::vector<V> vertices = star_polygon(rng, V::Zero(), 8.0, 3 + polygon % 9);
    for (int point = 0; point < 50; ++point) {
      const V p(coordinate(rng), coordinate(rng));
      const double d = polygon_signed_distance(vertices, p);
      const bool in = inside_by_angles(vertices, p);
      inside += in ? 1 : 0;
      EXPECT_EQ(d < 0.0, in) << polygon << " " << p.transpose();
      EXPECT_EQ(polygon_contains(vertices, p), in);
      EXPECT_NEAR(std::abs(d), sampled_distance(vertices, p, kStep), kStep / 2 + 1e-12);
    }
  }
  EXPECT_GT(inside, 150);  // both signs are exercised (of 2000 points)
}

TEST(ObstacleGeometry, CircleAndArenaSignedDistancesMatchDenseSampling) {
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> coordinate(-15.0, 15.0);
  const Arena arena{{-10.0, -4.0}, {6.0, 9.0}};
  const std::vector<V> walls{arena.min, {arena.max.x(), arena.min.y()}, arena.max, {arena.min.x(), arena.max.y()}};
  std::vector<V> circle;
  const V center(1.0, -2.0);
  for (int k = 0; k < 20000; ++k) {
    const double a = 2.0 * std::numbers::pi * k / 20000.0;
    circle.push_back(center + 3.0 * V(std::cos(a), std::sin(a)));
  }
  for (int point = 0; point < 500; ++point) {
    const V p(coordinate(rng), coordinate(rng));
    const bool in_arena =
        p.x() > arena.min.x() && p.x() < arena.max.x() && p.y() > arena.min.y() && p.y() < arena.max.y();
    const double wall = sampled_distance(walls, p, 1e-3);
    EXPECT_NEAR(arena_signed_distance(arena, p), in_arena ? wall : -wall, 5e-4 + 1e-12) << p.transpose();
    const double c = circle_signed_distance(p, center, 3.0);
    EXPECT_EQ(c < 0.0, (p - center).norm() < 3.0);
    EXPECT_NEAR(std::abs(c), sampled_distance(circle, p, 1.0), 1e-3);
  }
}

// Whether two segments cross, by solving a + s (b − a) = c + u (d − c): for points in general position.
bool crosses_parametric(const V& a, const V& b, const V& c, const V& d) {
  Eigen::Matrix2d m;
  m.col(0) = b - a;
  m.col(1) = c - d;
  if (std::abs(m.determinant()) < 1e-15) return false;
  const V su = m.inverse() * (c - a);
  return su.x() >= 0.0 && su.x() <= 1.0 && su.y() >= 0.0 && su.y() <= 1.0;
}

TEST(ObstacleGeometry, SelfIntersectionAgreesWithAParametricCheckOfEveryPairOfEdges) {
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> coordinate(-10.0, 10.0);
  int simple = 0, crossing = 0;
  for (int polygon = 0; polygon < 2000; ++polygon) {
    std::vector<V> vertices(4 + polygon % 5);
    for (V& v : vertices) v = {coordinate(rng), coordinate(rng)};
    const std::size_t n = vertices.size();
    std::optional<EdgeCrossing> expected;
    for (std::size_t i = 0; i < n && !expected; ++i) {
      for (std::size_t j = i + 2; j < n && !expected; ++j) {
        if (i == 0 && j == n - 1) continue;  // neighbours through the closing edge
        if (crosses_parametric(vertices[i], vertices[(i + 1) % n], vertices[j], vertices[(j + 1) % n])) {
          expected = EdgeCrossing{i, j};
        }
      }
    }
    const std::optional<EdgeCrossing> found = polygon_self_intersection(vertices);
    ASSERT_EQ(found.has_value(), expected.has_value()) << polygon;
    if (found) {
      EXPECT_EQ(found->first, expected->first);
      EXPECT_EQ(found->second, expected->second);
      ++crossing;
    } else {
      ++simple;
    }
  }
  EXPECT_GT(simple, 100);
  EXPECT_GT(crossing, 100);
  // Star polygons are simple; the degenerate cases that a crossing test alone would miss are not.
  for (int polygon = 0; polygon < 100; ++polygon) {
    EXPECT_FALSE(polygon_self_intersection(star_polygon(rng, V(3.0, 4.0), 5.0, 3 + polygon % 30)).has_value());
  }
  EXPECT_TRUE(polygon_self_intersection({{0, 0}, {4, 0}, {2, 0}, {2, 3}}).has_value());                   // folds back
  EXPECT_TRUE(polygon_self_intersection({{0, 0}, {4, 0}, {4, 0}, {2, 3}}).has_value());                   // repeated
  EXPECT_TRUE(polygon_self_intersection({{0, 0}, {4, 0}, {4, 4}, {2, 0}, {0, 4}}).has_value());           // touches
  EXPECT_FALSE(polygon_self_intersection({{0, 0}, {4, 0}, {4, 1}, {1, 1}, {1, 4}, {0, 4}}).has_value());  // an L
}

// A seeded random field of circles and polygons in a square of side `size`.
std::vector<Obstacle> random_field(std::mt19937_64& rng, std::size_t count, double size) {
  std::uniform_real_distribution<double> coordinate(0.0, size);
  std::uniform_real_distribution<double> radius(0.2, 3.0);
  std::vector<Obstacle> field;
  for (std::size_t i = 0; i < count; ++i) {
    const V center(coordinate(rng), coordinate(rng));
    if (i % 2 == 0) {
      field.push_back(Obstacle::circle(center, radius(rng)));
    } else {
      field.push_back(Obstacle::polygon(star_polygon(rng, center, radius(rng) * 1.5, 3 + i % 7)));
    }
  }
  return field;
}

ObstacleDistance brute_nearest(const std::vector<Obstacle>& obstacles, const std::optional<Arena>& arena, const V& p) {
  ObstacleDistance best{std::numeric_limits<double>::infinity(), ObstacleDistance::kNone};
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    const double d = obstacle_signed_distance(obstacles[i], p);
    if (d < best.distance) best = {d, i};
  }
  if (arena && arena_signed_distance(*arena, p) < best.distance)
    best = {arena_signed_distance(*arena, p), ObstacleDistance::kArena};
  return best;
}

TEST(ObstacleField, NearestAndWithinAreThoseOfEveryObstacle) {
  std::mt19937_64 rng(24);
  for (const std::size_t count : {1U, 2U, 7U, 50U, 300U}) {
    const std::vector<Obstacle> obstacles = random_field(rng, count, 100.0);
    const std::optional<Arena> arena =
        count % 2 ? std::optional<Arena>(Arena{{-5.0, -5.0}, {105.0, 105.0}}) : std::nullopt;
    const ObstacleField field(obstacles, arena);
    std::uniform_real_distribution<double> coordinate(-150.0, 250.0);  // inside the grid and far outside it
    std::uniform_real_distribution<double> reach(-1.0, 20.0);
    std::vector<std::size_t> within;
    for (int point = 0; point < 400; ++point) {
      const V p(coordinate(rng), coordinate(rng));
      const ObstacleDistance expected = brute_nearest(obstacles, arena, p);
      const ObstacleDistance found = field.nearest(p);
      EXPECT_EQ(found.distance, expected.distance) << count << " " << p.transpose();
      EXPECT_EQ(found.obstacle, expected.obstacle);
      const double r = reach(rng);
      field.within(p, r, within);
      std::vector<std::size_t> brute;
      for (std::size_t i = 0; i < obstacles.size(); ++i) {
        if (obstacle_signed_distance(obstacles[i], p) <= r) brute.push_back(i);
      }
      EXPECT_EQ(within, brute);
    }
  }
  const ObstacleField open({}, std::nullopt);
  EXPECT_TRUE(open.empty());
  EXPECT_EQ(open.nearest(V(1.0, 2.0)).obstacle, ObstacleDistance::kNone);
}

TEST(ObstacleField, TheClearanceWatchFindsTheLeastDistanceAndTheFirstBreachOfEveryPosition) {
  std::mt19937_64 rng(25);
  std::normal_distribution<double> step(0.0, 0.05);
  for (int walk = 0; walk < 30; ++walk) {
    const std::vector<Obstacle> obstacles = random_field(rng, 10 + 10 * (walk % 5), 60.0);
    const std::optional<Arena> arena =
        walk % 3 ? std::optional<Arena>(Arena{{-2.0, -2.0}, {62.0, 62.0}}) : std::nullopt;
    const ObstacleField field(obstacles, arena);
    const double limit = 0.2 * (walk % 4);
    ClearanceWatch watch(limit);
    V p(30.0, 30.0);
    V velocity(0.01 * (walk % 7) - 0.03, 0.02);
    double least = std::numeric_limits<double>::infinity();
    std::optional<double> least_time, breach_time;
    std::size_t least_to = ObstacleDistance::kNone;
    for (int k = 0; k < 4000; ++k) {
      const double t = 0.01 * k;
      velocity += V(step(rng), step(rng)) * 0.1;
      p += velocity;
      watch.add(field, t, p);
      const ObstacleDistance d = brute_nearest(obstacles, arena, p);
      if (d.distance < least) {
        least = d.distance;
        least_time = t;
        least_to = d.obstacle;
      }
      if (!breach_time && d.distance < limit) breach_time = t;
    }
    ASSERT_TRUE(watch.least().has_value());
    EXPECT_EQ(watch.least()->nearest.distance, least) << walk;
    EXPECT_EQ(watch.least()->time_s, *least_time);
    EXPECT_EQ(watch.least()->nearest.obstacle, least_to);
    EXPECT_EQ(watch.first_breach().has_value(), breach_time.has_value());
    if (breach_time) {
      EXPECT_EQ(watch.first_breach()->time_s, *breach_time);
    }
  }
}

// The default plan sampled coarsely, so that brute force over every sample stays cheap.
PlanningParams coarse_plan() {
  PlanningParams params;
  params.dt = 0.05;
  return params;
}

TEST(ObstaclePlan, EachRobotsClearanceIsTheLeastOverEverySampleAndObstacle) {
  std::mt19937_64 rng(26);
  std::uniform_real_distribution<double> x(-10.0, 110.0);
  std::uniform_real_distribution<double> y(-65.0, 45.0);
  std::uniform_real_distribution<double> size(0.3, 4.0);
  int refused = 0, clear = 0;
  for (int field = 0; field < 60; ++field) {
    PlanningParams params = coarse_plan();
    params.robot.clearance = 0.25 * (field % 3);
    for (int i = 0; i < 1 + field % 12; ++i) {
      const V c(x(rng), y(rng));
      params.obstacles.obstacles.push_back(
          i % 2 ? Obstacle::circle(c, size(rng), "o" + std::to_string(i))
                : Obstacle::polygon(star_polygon(rng, c, size(rng), 3 + static_cast<std::size_t>(i) % 6)));
    }
    if (field % 4 == 0) {
      params.obstacles.arena_min = {-15.0, -70.0};
      params.obstacles.arena_max = {115.0, 50.0};
    }
    const Plan plan = make_plan(params);
    const double limit = params.robot.radius + params.robot.clearance;
    const std::optional<Arena> arena = params.obstacles.arena();
    bool any_breach = false;
    for (std::size_t r = 0; r < plan.robots.size(); ++r) {
      double least = std::numeric_limits<double>::infinity();
      double least_t = 0.0;
      std::optional<double> first;
      for (std::size_t k = 0; k < plan.times.size(); ++k) {
        const ReferenceState s = reference_at(plan, r, plan.times[k]);
        const double d = brute_nearest(params.obstacles.obstacles, arena, {s.x, s.y}).distance;
        if (d < least) {
          least = d;
          least_t = plan.times[k];
        }
        if (!first && d < limit) first = plan.times[k];
      }
      const std::optional<RobotClearance>& c = plan.robots[r].clearance;
      ASSERT_TRUE(c.has_value());
      // The library samples with PlanSampler, the brute force with reference_at: the same to a rounding.
      EXPECT_NEAR(c->least.distance_m, least, 1e-9) << field << " " << r;
      EXPECT_NEAR(c->least.time_s, least_t, 1e-9);
      EXPECT_DOUBLE_EQ(c->least.clearance_m, c->least.distance_m - params.robot.radius);
      ASSERT_EQ(c->breach.has_value(), first.has_value()) << field << " " << r;
      if (first) {
        EXPECT_NEAR(c->breach->time_s, *first, 1e-9);
      }
      any_breach = any_breach || first.has_value();
    }
    EXPECT_EQ(plan.is_drivable(), !any_breach);
    (any_breach ? refused : clear) += 1;
  }
  EXPECT_GT(refused, 10);
  EXPECT_GT(clear, 10);
}

TEST(ObstaclePlan, AnObstacleOnTheWayIsRefusedNamingTheRobotTheObstacleTheTimeAndTheDistance) {
  PlanningParams params = coarse_plan();
  params.obstacles.obstacles = {Obstacle::circle({41.681194411743235, -34.22124232494656}, 1.0, "rock")};
  const Plan plan = make_plan(params);
  ASSERT_FALSE(plan.is_drivable());
  const RobotClearance& leader = *plan.robots[0].clearance;
  ASSERT_TRUE(leader.breach.has_value());
  EXPECT_EQ(leader.least.to, "rock");
  EXPECT_LT(leader.least.distance_m, 0.0);
  EXPECT_NEAR(leader.least.time_s, 60.0, 0.05);
  const std::string expected =
      "leader: comes within " + format_value(leader.breach->distance_m) +
      " m of rock at t = " + format_value(leader.breach->time_s) + " s ([" + format_value(leader.breach->position.x()) +
      ", " + format_value(leader.breach->position.y()) +
      "]), closer than robot.radius + robot.clearance = 0.3 m (nearest: enters rock by " +
      format_value(-leader.least.distance_m) + " m at t = " + format_value(leader.least.time_s) + " s ([" +
      format_value(leader.least.position.x()) + ", " + format_value(leader.least.position.y()) + "]))";
  ASSERT_FALSE(plan.refusals().empty());
  EXPECT_EQ(plan.refusals().front(), expected);
  try {
    require_drivable(plan, false);
    ADD_FAILURE() << "not refused";
  } catch (const std::runtime_error& error) {
    const std::string what = error.what();
    EXPECT_NE(what.find(expected), std::string::npos) << what;
    EXPECT_NE(what.find("(move the path's waypoints or the obstacles, or pass --allow-infeasible)"), std::string::npos);
  }
  EXPECT_NO_THROW(require_drivable(plan, true));
  // The arena's walls: a robot outside it is refused with how far.
  params.obstacles.obstacles.clear();
  params.obstacles.arena_min = {-20.0, -20.0};
  params.obstacles.arena_max = {120.0, 60.0};
  const Plan fenced = make_plan(params);
  ASSERT_FALSE(fenced.is_drivable());
  EXPECT_EQ(fenced.robots[0].clearance->least.to, "the arena's wall");
  EXPECT_NE(fenced.refusals().front().find("(nearest: leaves the arena by "), std::string::npos);
}

TEST(ObstaclePlan, WithoutObstaclesThePlanHasNoClearanceAndDistanceQueriesAreOpen) {
  const Plan plan = make_plan(coarse_plan());
  EXPECT_EQ(plan.obstacles, nullptr);
  for (const RobotPlan& robot : plan.robots) EXPECT_FALSE(robot.clearance.has_value());
  EXPECT_EQ(obstacle_distance_at(plan, 1, 3.0).obstacle, ObstacleDistance::kNone);
  EXPECT_EQ(obstacle_distance_at(plan, 1, 3.0).distance, std::numeric_limits<double>::infinity());
  PlanningParams params = coarse_plan();
  params.obstacles.obstacles = {Obstacle::circle({50.0, 10.0}, 2.0)};
  const Plan with = make_plan(params);
  const ReferenceState s = reference_at(with, 2, 30.0);
  EXPECT_EQ(obstacle_distance_at(with, 2, 30.0).distance, circle_signed_distance({s.x, s.y}, {50.0, 10.0}, 2.0));
  EXPECT_EQ(with.obstacles->label(0), "obstacles[0]");
}

TEST(ObstacleParams, EveryRuleIsRefusedNamingTheKey) {
  const auto refused = [](ObstacleParams params, const std::string& key, const std::string& message) {
    expect_parameter_message([&] { params.validate(); }, key, message);
  };
  const Obstacle square = Obstacle::polygon({{0, 0}, {1, 0}, {1, 1}, {0, 1}}, "box");
  ObstacleParams p;
  p.obstacles = {square, Obstacle::circle({5, 5}, 1.0, "box")};
  refused(p, "obstacles[1].name", "box is also the name of obstacles[0]");
  p.obstacles = {Obstacle::circle({5, 5}, 1.0, "9lives")};
  refused(p, "obstacles[0].name",
          "is not a name: an obstacle's name, like a robot's, is a letter, then letters, digits or '_', at most 64 "
          "characters");
  p.obstacles = {Obstacle::circle({5, 5}, 0.0)};
  refused(p, "obstacles[0].circle.radius", "0 must be greater than 0");
  p.obstacles = {Obstacle::circle({2e6, 5}, 1.0)};
  refused(p, "obstacles[0].circle.x", "2000000 m must be at most 1e6 m");
  p.obstacles = {Obstacle::polygon({{0, 0}, {1, 0}})};
  refused(p, "obstacles[0].polygon", "2 vertices given, a polygon needs at least 3");
  p.obstacles = {Obstacle::polygon({{0, 0}, {2, 2}, {2, 0}, {0, 2}})};
  refused(p, "obstacles[0].polygon",
          "edges 0 ([0, 0] to [2, 2]) and 2 ([2, 0] to [0, 2]) meet: a polygon must not intersect itself");
  p.obstacles = {Obstacle::polygon({{0, 0}, {1, 1}, {3, 3}})};  // no area: it folds back on itself
  refused(p, "obstacles[0].polygon",
          "edges 0 ([0, 0] to [1, 1]) and 2 ([3, 3] to [0, 0]) meet: a polygon must not intersect itself");
  p.obstacles = {Obstacle::polygon({{0, 0}, {1, 0}, {std::nan(""), 1}})};
  refused(p, "obstacles[0].polygon[2][0]", "nan is not a finite number");
  p.obstacles.clear();
  p.arena_min = {0, 0};
  refused(p, "arena.max", "arena.min is given, so this corner is needed too");
  p.arena_max = {10, 0};
  refused(p, "arena.min[1]", "0 must be less than arena.max[1] (0)");
  p.arena_max = {10, 10};
  EXPECT_NO_THROW(p.validate());
  ASSERT_TRUE(p.arena().has_value());
  EXPECT_EQ(p.arena()->max, V(10, 10));
}

}  // namespace
}  // namespace formation
