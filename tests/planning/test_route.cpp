// Routes among obstacles (planning/route.hpp): the visibility graph's shortest polyline against Dijkstra on a
// dense grid and against every obstacle by brute force; `leader.path: auto` on seeded random fields, every
// robot's reference at every plan sample against every obstacle by brute force; a wall with a gap narrower
// or wider than the formation, refused with the gap's width and the walls' names, or passed; and every
// refusal's message.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <queue>
#include <random>
#include <string>
#include <vector>

#include "formation/core/parameters.hpp"
#include "formation/core/validation.hpp"
#include "formation/planning/plan.hpp"
#include "formation/planning/route.hpp"

namespace formation {
namespace {

using V = Eigen::Vector2d;

// The least signed distance from p to every obstacle and the arena's walls, one by one.
double brute_distance(const std::vector<Obstacle>& obstacles, const std::optional<Arena>& arena, const V& p) {
  double least = arena ? arena_signed_distance(*arena, p) : std::numeric_limits<double>::infinity();
  for (const Obstacle& o : obstacles) least = std::min(least, obstacle_signed_distance(o, p));
  return least;
}

// The least brute_distance over points every `step` along the polyline.
double polyline_clearance(const std::vector<Obstacle>& obstacles, const std::optional<Arena>& arena,
                          const std::vector<V>& polyline, double step) {
  double least = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < polyline.size(); ++i) {
    const int n = std::max(1, static_cast<int>(std::ceil((polyline[i] - polyline[i - 1]).norm() / step)));
    for (int k = 0; k <= n; ++k) {
      const V p = polyline[i - 1] + (polyline[i] - polyline[i - 1]) * (static_cast<double>(k) / n);
      least = std::min(least, brute_distance(obstacles, arena, p));
    }
  }
  return least;
}

double polyline_length(const std::vector<V>& polyline) {
  double length = 0.0;
  for (std::size_t i = 1; i < polyline.size(); ++i) length += (polyline[i] - polyline[i - 1]).norm();
  return length;
}

// A star-shaped polygon around `center`: vertices at increasing angles, so simple.
std::vector<V> star(std::mt19937_64& rng, const V& center, double size, int n) {
  std::uniform_real_distribution<double> radius(0.4 * size, size);
  std::vector<V> vertices;
  for (int i = 0; i < n; ++i) {
    const double angle = 2.0 * std::numbers::pi * i / n;
    vertices.push_back(center + radius(rng) * V(std::cos(angle), std::sin(angle)));
  }
  return vertices;
}

// Circles and star polygons in [x0, x1] × [y0, y1], none within `keep` of the points in `away`.
std::vector<Obstacle> random_field(std::mt19937_64& rng, int count, double x0, double x1, double y0, double y1,
                                   const std::vector<V>& away, double keep) {
  std::uniform_real_distribution<double> x(x0, x1);
  std::uniform_real_distribution<double> y(y0, y1);
  std::uniform_real_distribution<double> size(0.5, 3.0);
  std::vector<Obstacle> obstacles;
  while (static_cast<int>(obstacles.size()) < count) {
    const V c(x(rng), y(rng));
    const double s = size(rng);
    const Obstacle o = rng() % 3 == 0 ? Obstacle::polygon(star(rng, c, s, 3 + static_cast<int>(rng() % 6)))
                                      : Obstacle::circle(c, s);
    const bool near = std::any_of(away.begin(), away.end(),
                                  [&](const V& p) { return obstacle_signed_distance(o, p) < keep; });
    if (!near) obstacles.push_back(o);
  }
  return obstacles;
}

// The shortest path on a grid of spacing h (16 neighbours: the 8 around and the knight's moves) through the
// nodes at least `radius` from every obstacle, along edges whose midpoints keep it too.
std::optional<double> grid_shortest(const std::vector<Obstacle>& obstacles, const std::optional<Arena>& arena,
                                    const V& lo, const V& hi, double h, const V& from, const V& to, double radius) {
  const int nx = static_cast<int>(std::round((hi.x() - lo.x()) / h)) + 1;
  const int ny = static_cast<int>(std::round((hi.y() - lo.y()) / h)) + 1;
  const auto id = [&](int i, int j) { return static_cast<std::size_t>(j) * nx + i; };
  std::vector<bool> free(static_cast<std::size_t>(nx) * ny);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      free[id(i, j)] = brute_distance(obstacles, arena, lo + h * V(i, j)) >= radius;
    }
  }
  const auto node_of = [&](const V& p) {
    return std::pair{static_cast<int>(std::round((p.x() - lo.x()) / h)),
                     static_cast<int>(std::round((p.y() - lo.y()) / h))};
  };
  const auto [si, sj] = node_of(from);
  const auto [ti, tj] = node_of(to);
  std::vector<double> dist(free.size(), std::numeric_limits<double>::infinity());
  using Entry = std::pair<double, std::size_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue;
  dist[id(si, sj)] = 0.0;
  queue.emplace(0.0, id(si, sj));
  static constexpr int kMoves[16][2]{{1, 0},  {-1, 0}, {0, 1},  {0, -1}, {1, 1},   {1, -1},  {-1, 1}, {-1, -1},
                                     {2, 1},  {2, -1}, {-2, 1}, {-2, -1}, {1, 2},  {1, -2},  {-1, 2}, {-1, -2}};
  while (!queue.empty()) {
    const auto [d, k] = queue.top();
    queue.pop();
    if (d > dist[k]) continue;
    const int i = static_cast<int>(k % nx);
    const int j = static_cast<int>(k / nx);
    if (i == ti && j == tj) return d + (lo + h * V(si, sj) - from).norm() + (lo + h * V(ti, tj) - to).norm();
    for (const auto& m : kMoves) {
      const int a = i + m[0];
      const int b = j + m[1];
      if (a < 0 || b < 0 || a >= nx || b >= ny || !free[id(a, b)]) continue;
      if (brute_distance(obstacles, arena, lo + h * V(i + 0.5 * m[0], j + 0.5 * m[1])) < radius) continue;
      const double next = d + h * std::hypot(m[0], m[1]);
      if (next < dist[id(a, b)]) {
        dist[id(a, b)] = next;
        queue.emplace(next, id(a, b));
      }
    }
  }
  return std::nullopt;
}

TEST(AutoRoute, ReachAddsTheOffsetsAlongEachChain) {
  const std::vector<FollowerSpec> followers{{"a", {-3.0, 4.0}, "leader"},
                                            {"b", {0.0, -2.0}, "leader"},
                                            {"c", {-1.0, 0.0}, "a"},
                                            {"d", {0.0, 1.5}, "c"}};
  EXPECT_DOUBLE_EQ(formation_reach(followers), 5.0 + 1.0 + 1.5);
  EXPECT_DOUBLE_EQ(formation_reach({}), 0.0);
  // The default triangle (side 10): both followers 10 m from the leader.
  EXPECT_NEAR(formation_reach(formation_followers(FormationParams{})), 10.0, 1e-12);
}

// The visibility graph's polyline keeps the radius from every obstacle (brute force every 1 cm), is no longer
// than the grid's shortest path but for the rings' overshoot, and not much shorter.
TEST(AutoRoute, ShortestPolylineIsClearAndAgreesWithDijkstraOnADenseGrid) {
  std::mt19937_64 rng(21);
  const V from(0.0, 0.0);
  const V to(30.0, 3.0);
  const std::optional<Arena> arena = Arena{{-6.0, -12.0}, {36.0, 14.0}};
  const double radius = 1.0;
  int compared = 0;
  for (int field_index = 0; field_index < 12; ++field_index) {
    const std::vector<Obstacle> obstacles = random_field(rng, 7, 4.0, 26.0, -8.0, 10.0, {from, to}, 2.0);
    const ObstacleField field(obstacles, arena);
    const std::vector<V> polyline = shortest_clear_polyline(field, from, to, radius);
    const std::optional<double> grid = grid_shortest(obstacles, arena, {-6.0, -12.0}, {36.0, 14.0}, 0.25, from, to,
                                                     radius);
    if (polyline.empty()) continue;
    EXPECT_EQ(polyline.front(), from);
    EXPECT_EQ(polyline.back(), to);
    EXPECT_GE(polyline_clearance(obstacles, arena, polyline, 0.01), radius - 1e-9) << "field " << field_index;
    if (!grid) continue;
    ++compared;
    const double length = polyline_length(polyline);
    // The rings circumscribe the grown obstacles (≤ 0.6% longer round them, and the grid's edges may dip a
    // little into the grown obstacles); the grid's 16 directions are at most 2.7% longer than a straight line.
    EXPECT_LE(length, *grid * 1.01 + 0.1) << "field " << field_index;
    EXPECT_GE(length * 1.03 + 1.0, *grid) << "field " << field_index;
  }
  EXPECT_GE(compared, 8);
}

PlanningParams field_params(std::vector<Obstacle> obstacles, const Arena& arena, const Pose2& start, const Pose2& goal) {
  PlanningParams params;
  params.leader.start = start;
  params.leader.goal = goal;
  params.leader.path = PathKind::automatic;
  params.formation.side = 3.0;
  params.robot.clearance = 0.2;
  params.dt = 0.05;
  params.obstacles.obstacles = std::move(obstacles);
  params.obstacles.arena_min = {arena.min.x(), arena.min.y()};
  params.obstacles.arena_max = {arena.max.x(), arena.max.y()};
  return params;
}

// `auto` on seeded random fields: every robot's reference at every sample keeps robot.radius +
// robot.clearance from every obstacle and the arena's walls (each one by one); where no route is found,
// the refusal says why.
TEST(AutoRoute, AutoKeepsEveryRobotClearOnRandomFields) {
  std::mt19937_64 rng(2113);
  const Arena arena{{-10.0, -20.0}, {70.0, 20.0}};
  const Pose2 start{0.0, 0.0, 0.0};
  const Pose2 goal{60.0, 0.0, 0.0};
  int planned = 0;
  int refused = 0;
  for (int field_index = 0; field_index < 150; ++field_index) {
    std::uniform_int_distribution<int> count(4, 14);
    PlanningParams params = field_params(
        random_field(rng, count(rng), 8.0, 52.0, -16.0, 16.0, {{start.x, start.y}, {goal.x, goal.y}}, 5.0), arena,
        start, goal);
    const double footprint = footprint_radius(params);
    ASSERT_NEAR(footprint, 3.0 + 0.3 + 0.2, 1e-12);
    try {
      const Plan plan = make_plan(params);
      ++planned;
      const double limit = params.robot.radius + params.robot.clearance;
      double least = std::numeric_limits<double>::infinity();
      // Every sample and the midpoints between them: 2.5 cm apart at the leader's 1 m/s.
      PlanSampler sampler(plan);
      for (std::size_t k = 0; k < plan.times.size(); ++k) {
        for (const double t : {plan.times[k], plan.times[k] + 0.5 * params.dt}) {
          for (const ReferenceState& s : sampler.at(t)) {
            least = std::min(least, brute_distance(params.obstacles.obstacles, params.obstacles.arena(), {s.x, s.y}));
          }
        }
      }
      for (const RobotPlan& robot : plan.robots) {
        ASSERT_TRUE(robot.clearance.has_value());
        EXPECT_FALSE(robot.clearance->breach.has_value()) << "field " << field_index;
      }
      EXPECT_GE(least, limit) << "field " << field_index;
    } catch (const ParameterError& error) {
      ++refused;
      EXPECT_EQ(error.field(), "leader.path");
      const std::string message = error.what();
      EXPECT_NE(message.find("leader.path: auto: no route from [0, 0] to [60, 0] keeps the formation's footprint 3.5 m"
                             " (+ a margin of 0.175 m) from every obstacle: it needs passages 7.35 m wide"),
                std::string::npos)
          << message;
      EXPECT_NE(message.find("; closed by "), std::string::npos) << message;
    }
  }
  EXPECT_GE(planned, 100);
  EXPECT_GE(refused, 5);
}

// A wall across the arena with one gap: narrower than the formation needs, refused with the gap's width and
// the two walls; wider, the route goes through it and every robot stays clear.
TEST(AutoRoute, AWallWithAGapIsPassedOrRefusedByTheGapsWidth) {
  std::mt19937_64 rng(7);
  const Arena arena{{-10.0, -20.0}, {70.0, 20.0}};
  const Pose2 start{0.0, 0.0, 0.0};
  const Pose2 goal{60.0, 0.0, 0.0};
  int passed = 0;
  for (int trial = 0; trial < 100; ++trial) {
    std::uniform_real_distribution<double> centre(-8.0, 8.0);
    std::uniform_real_distribution<double> ratio(0.3, 2.0);
    const double needed = 2.0 * 1.05 * 3.5;
    const double gap = needed * ratio(rng);
    const double c = centre(rng);
    const double bottom = c - 0.5 * gap;
    const double top = c + 0.5 * gap;
    std::vector<Obstacle> wall{
        Obstacle::polygon({{29.0, -25.0}, {31.0, -25.0}, {31.0, bottom}, {29.0, bottom}}, "lower"),
        Obstacle::polygon({{29.0, top}, {31.0, top}, {31.0, 25.0}, {29.0, 25.0}}, "upper")};
    const PlanningParams params = field_params(std::move(wall), arena, start, goal);
    if (gap < needed * 0.99) {
      try {
        static_cast<void>(make_plan(params));
        ADD_FAILURE() << "a gap of " << gap << " m was passed";
      } catch (const ParameterError& error) {
        const std::string message = error.what();
        EXPECT_NE(message.find("it needs passages 7.35 m wide; the narrowest passage of the widest way is " +
                               format_value(gap) + " m, between "),
                  std::string::npos)
            << message;
        EXPECT_TRUE(message.find("between lower and upper") != std::string::npos ||
                    message.find("between upper and lower") != std::string::npos)
            << message;
        EXPECT_NE(message.find("; closed by lower, upper and the arena's wall"), std::string::npos) << message;
      }
    } else if (gap > needed * 1.05) {
      const Plan plan = make_plan(params);
      ++passed;
      for (const RobotPlan& robot : plan.robots) EXPECT_FALSE(robot.clearance->breach.has_value()) << gap;
    }
  }
  EXPECT_GE(passed, 30);
}

TEST(AutoRoute, RefusesAnEndTooCloseAndTooManyObstacles) {
  const Arena arena{{-10.0, -20.0}, {70.0, 20.0}};
  PlanningParams params =
      field_params({Obstacle::circle({2.0, 0.0}, 1.0, "rock")}, arena, {0.0, 0.0, 0.0}, {60.0, 0.0, 0.0});
  try {
    static_cast<void>(make_plan(params));
    ADD_FAILURE() << "no refusal";
  } catch (const ParameterError& error) {
    EXPECT_EQ(std::string(error.what()),
              "leader.path: auto: the start [0, 0] is 1 m from rock: the formation's footprint needs 3.5 m (+ a "
              "margin of 0.175 m) around the leader");
  }
  params.obstacles.obstacles = {Obstacle::circle({40.0, 0.0}, 1.0), Obstacle::circle({50.0, -10.0}, 1.0)};
  params.leader.waypoints = {{40.0, 3.0, std::nullopt}};
  try {
    static_cast<void>(make_plan(params));
    ADD_FAILURE() << "no refusal";
  } catch (const ParameterError& error) {
    EXPECT_EQ(std::string(error.what()),
              "leader.path: auto: leader.waypoints[0] [40, 3] is 2 m from obstacles[0]: the formation's footprint "
              "needs 3.5 m (+ a margin of 0.175 m) around the leader");
  }
  // The arena's wall counts as much as an obstacle.
  params.leader.waypoints.clear();
  params.obstacles.obstacles.clear();
  params.leader.goal = {68.0, 0.0, 0.0};
  try {
    static_cast<void>(make_plan(params));
    ADD_FAILURE() << "no refusal";
  } catch (const ParameterError& error) {
    EXPECT_EQ(std::string(error.what()),
              "leader.path: auto: the goal [68, 0] is 2 m from the arena's wall: the formation's footprint needs 3.5 "
              "m (+ a margin of 0.175 m) around the leader");
  }
  params.leader.goal = {60.0, 0.0, 0.0};
  for (int i = 0; i <= static_cast<int>(kMaxRouteObstacles); ++i) {
    params.obstacles.obstacles.push_back(Obstacle::circle({20.0 + 0.01 * i, 15.0}, 0.1));
  }
  try {
    static_cast<void>(make_plan(params));
    ADD_FAILURE() << "no refusal";
  } catch (const ParameterError& error) {
    EXPECT_EQ(std::string(error.what()),
              "leader.path: auto: searches among at most 2000 obstacles with at most 20000 polygon vertices in all; "
              "the scenario has 2001 with 0");
  }
}

// A goal shut inside a ring of touching rocks: no way through at all.
TEST(AutoRoute, AGoalShutInHasNoWayThrough) {
  std::vector<Obstacle> ring;
  for (int i = 0; i < 12; ++i) {
    const double angle = 2.0 * std::numbers::pi * i / 12.0;
    ring.push_back(Obstacle::circle(V(40.0, 0.0) + 12.0 * V(std::cos(angle), std::sin(angle)), 3.5,
                                    "r" + std::to_string(i)));
  }
  const PlanningParams params = field_params(ring, {{-10.0, -20.0}, {70.0, 20.0}}, {0.0, 0.0, 0.0}, {40.0, 0.0, 0.0});
  try {
    static_cast<void>(make_plan(params));
    ADD_FAILURE() << "no refusal";
  } catch (const ParameterError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("; there is no way through at all; closed by r0, r1, r2, r3, r4, r5, r6, r7 and 5 more"),
              std::string::npos)
        << message;
  }
}

// Without obstacles auto is the straight way; `route_poses` leaves auto to the planner.
TEST(AutoRoute, WithoutObstaclesTheRouteIsTheDirectLeg) {
  const ObstacleField field({}, std::nullopt);
  const Route route = find_route(field, {0.0, 0.0, 0.0}, {}, {20.0, 5.0, 0.5}, 3.0);
  EXPECT_EQ(route.status, RouteStatus::found);
  EXPECT_TRUE(route.waypoints.empty());
  EXPECT_EQ(route.polyline, (std::vector<V>{{0.0, 0.0}, {20.0, 5.0}}));
  EXPECT_THROW(static_cast<void>(make_route(PathKind::automatic, {0.0, 0.0, 0.0}, {}, {20.0, 5.0, 0.5})),
               ParameterError);
  // A waypoint on the point before it leaves a leg of no length: refused before any search.
  PlanningParams params;
  params.leader.path = PathKind::automatic;
  params.leader.waypoints = {{40.0, 10.0, std::nullopt}, {40.0, 10.0, std::nullopt}};
  try {
    params.validate();
    ADD_FAILURE() << "no refusal";
  } catch (const ParameterError& error) {
    EXPECT_EQ(std::string(error.what()),
              "leader.waypoints[1]: (40, 10) coincides with the previous point of the route");
  }
}

}  // namespace
}  // namespace formation
