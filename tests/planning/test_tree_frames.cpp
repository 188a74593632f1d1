// A tree of followers' frames (plan.cpp's TreeFrames, docs/design.md "The cost model"), each made once per
// robot and sample from its parent's stencil s − h, s, s + h, against the nested differences it replaces:
// every robot re-composing its ancestors at s plus each sequence of ±h, written out here as the
// independent computation. Equal to the last bit to three levels below the leader, within a stated
// tolerance at four; exact in closed-form cases at any depth.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "formation/planning/plan.hpp"
#include "formation/planning/plan_work.hpp"
#include "support/expect_parameter_error.hpp"
#include "support/random_trees.hpp"

namespace formation {
namespace {

using test_support::random_tree;

// The nested central differences: follower i's θ'' at s is (θ'(s + h) − θ'(s − h)) / 2h, each θ' from its
// parent's frame at that arc length, made the same way, up to the leader's path; frames cached by (robot, s).
class NestedFrames {
 public:
  explicit NestedFrames(const Plan& plan) : plan_(plan) {}

  [[nodiscard]] ReferenceState reference(std::size_t r, double t) const {
    const ProfileSample leader = plan_.profile().at(t);
    return along(r, leader.s, leader.v, leader.a, t);
  }

  [[nodiscard]] FrameMotion motion(std::size_t r, double t) const {
    const ProfileSample leader = plan_.profile().at(t);
    return at_speed(frame(r, leader.s), leader.v, leader.a);
  }

 private:
  [[nodiscard]] ReferenceState along(std::size_t r, double s, double v, double a, double t) const {
    const FrameMotion parent = frame(parent_of(r), s);
    return reference_from_geometry(t, attached_point_motion(parent, plan_.robots[r].offset), parent.heading,
                                   parent.omega, v, a, plan_.params.robot.wheel_base);
  }

  [[nodiscard]] FrameMotion frame(std::size_t r, double s) const {
    if (const auto found = cache_.find({r, s}); found != cache_.end()) return found->second;
    FrameMotion geometry;
    if (r == 0) {
      geometry = plan_.leader.geometry_at(s);
    } else {
      geometry = attached_point_motion(frame(parent_of(r), s), plan_.robots[r].offset);
      const ReferenceState unit = along(r, s, 1.0, 0.0, 0.0);
      geometry.heading = unit.heading;
      geometry.omega = unit.omega;
      geometry.alpha = (along(r, s + h, 1.0, 0.0, 0.0).omega - along(r, s - h, 1.0, 0.0, 0.0).omega) / (2.0 * h);
    }
    cache_.emplace(std::pair{r, s}, geometry);
    return geometry;
  }

  [[nodiscard]] std::size_t parent_of(std::size_t r) const { return plan_.robots[r].parent_index.value_or(0); }

  static constexpr double h = 1e-3;
  const Plan& plan_;
  mutable std::map<std::pair<std::size_t, double>, FrameMotion> cache_;
};

PlanningParams tree_params(std::vector<FollowerSpec> followers) {
  PlanningParams params;
  params.leader.path = PathKind::hermite;
  params.formation.shape = FormationShape::custom;
  params.formation.followers = std::move(followers);
  params.dt = 0.5;
  return params;
}

// A chain of `count` followers, each `offset` in the frame of the one before it.
std::vector<FollowerSpec> chain(std::size_t count, const Eigen::Vector2d& offset) {
  std::vector<FollowerSpec> followers;
  for (std::size_t i = 0; i < count; ++i) {
    followers.push_back(
        {"c" + std::to_string(i), offset, i == 0 ? std::string(kLeaderName) : "c" + std::to_string(i - 1)});
  }
  return followers;
}

double relative(double a, double b) { return std::abs(a - b) / std::max(1.0, std::abs(b)); }

// To three levels every θ'' the references use is a central difference of exact θ' from the same frames:
// the same numbers. At four, the second level's θ'' at s ± h is one-sided (second order, as the central
// one), and the two differ by less than the rounding the nested differences themselves carry there: it
// grows about offset / h per level, ε·(6 m / 1 mm)³ ≈ 2e-5 at level four for these 2–6 m offsets.
TEST(TreeFrames, EqualTheNestedDifferencesToThreeLevelsAndWithinTheirRoundingAtFour) {
  std::mt19937 random(20261224);
  double worst_fourth = 0.0;
  for (int trial = 0; trial < 8; ++trial) {
    const Plan plan = make_plan(tree_params(random_tree(random, 4 + static_cast<std::size_t>(trial) * 2, 4, 4.0)));
    const NestedFrames nested(plan);
    PlanSampler sampler(plan);
    for (std::size_t k = 0; k < plan.times.size(); k += 3) {
      const double t = plan.times[k];
      const std::vector<ReferenceState>& states = sampler.at(t);
      for (std::size_t r = 1; r < plan.robots.size(); ++r) {
        const ReferenceState expected = nested.reference(r, t);
        const ReferenceState& got = states[r];
        if (plan.depth_of(r) <= 3) {
          if (plan.depth_of(r) >= 2) {  // the leader's own followers take the sampler's warm-started path
            EXPECT_EQ(got.x, expected.x) << trial << " " << r << " " << t;
            EXPECT_EQ(got.heading, expected.heading) << trial << " " << r << " " << t;
            EXPECT_EQ(got.omega, expected.omega) << trial << " " << r << " " << t;
            EXPECT_EQ(got.accel, expected.accel) << trial << " " << r << " " << t;
          }
          const ReferenceState exact = reference_at(plan, r, t);
          EXPECT_EQ(exact.omega, expected.omega) << trial << " " << r << " " << t;
          EXPECT_EQ(exact.v_left, expected.v_left) << trial << " " << r << " " << t;
        } else {
          for (const auto& [a, b] : {std::pair{got.omega, expected.omega}, std::pair{got.v_left, expected.v_left},
                                     std::pair{got.v_right, expected.v_right}, std::pair{got.accel, expected.accel}}) {
            worst_fourth = std::max(worst_fourth, relative(a, b));
          }
          EXPECT_NEAR(got.x, expected.x, 1e-9);
        }
        if (plan.depth_of(r) <= 2) {
          EXPECT_EQ(frame_motion_at(plan, r, t).alpha, nested.motion(r, t).alpha) << trial << " " << r << " " << t;
        }
      }
    }
  }
  EXPECT_LT(worst_fourth, 1e-5);
}

// The all-robot evaluations give each robot's own query to the last bit: references_at is reference_at,
// parent_frames_at is frame_motion_at of every robot with followers, PaperSampler is paper_velocity_at.
TEST(TreeFrames, AllRobotsAtOnceEqualEachRobotAlone) {
  std::mt19937 random(5);
  const Plan plan = make_plan(tree_params(random_tree(random, 12, 5, 4.0)));
  PaperSampler paper(plan);
  for (std::size_t k = 0; k < plan.times.size(); ++k) {
    const double t = plan.times[k];
    const std::vector<PaperVelocity>& papers = paper.at(k);
    const bool checked = k % 5 == 0 || k + 1 == plan.times.size();
    const std::vector<ReferenceState> states = checked ? references_at(plan, t) : std::vector<ReferenceState>{};
    const std::vector<FrameMotion> frames = checked ? parent_frames_at(plan, t) : std::vector<FrameMotion>{};
    for (std::size_t r = 0; r < plan.robots.size(); ++r) {
      const PaperVelocity alone = paper_velocity_at(plan, r, k);
      EXPECT_EQ(papers[r].v, alone.v) << r << " " << k;
      EXPECT_EQ(papers[r].omega, alone.omega) << r << " " << k;
      EXPECT_EQ(papers[r].v_left, alone.v_left) << r << " " << k;
      if (!checked) continue;
      const ReferenceState state = reference_at(plan, r, t);
      EXPECT_EQ(states[r].x, state.x) << r << " " << k;
      EXPECT_EQ(states[r].omega, state.omega) << r << " " << k;
      EXPECT_EQ(states[r].accel, state.accel) << r << " " << k;
      if (plan.children_of(r).empty()) continue;
      const FrameMotion motion = frame_motion_at(plan, r, t);
      EXPECT_EQ(frames[r].position, motion.position) << r << " " << k;
      EXPECT_EQ(frames[r].alpha, motion.alpha) << r << " " << k;
    }
  }
}

// A chain whose followers sit on their leaders (offset 0) drives the first one's path: every level's
// reference is the first's, to the last bit, at any depth.
TEST(TreeFrames, AChainOnItsHeadIsItsHeadAtAnyDepth) {
  std::vector<FollowerSpec> followers = chain(1, {-3.0, 1.0});
  for (const FollowerSpec& link : chain(300, {0.0, 0.0})) {
    followers.push_back({"z" + link.name, link.offset, link.parent == kLeaderName ? "c0" : "z" + link.parent});
  }
  const Plan plan = make_plan(tree_params(followers));
  PlanSampler sampler(plan);
  for (std::size_t k = 0; k < plan.times.size(); k += 7) {
    const std::vector<ReferenceState>& states = sampler.at(plan.times[k]);
    const ReferenceState head = reference_at(plan, 1, plan.times[k]);
    for (std::size_t r = 2; r < states.size(); ++r) {
      EXPECT_EQ(states[r].x, head.x) << r;
      EXPECT_EQ(states[r].omega, head.omega) << r;
      EXPECT_EQ(states[r].v_right, head.v_right) << r;
    }
  }
}

// Behind a leader on a straight line a chain moves as one rigid body: every robot at the sum of the offsets
// before it, at the leader's heading and speed, turning not at all, however deep.
TEST(TreeFrames, AThousandDeepChainOnAStraightLineTranslates) {
  PlanningParams params = tree_params(chain(999, {-3.0, 0.5}));
  params.leader.path = PathKind::cubic;
  params.leader.start = {0.0, 0.0, 0.0};
  params.leader.goal = {40.0, 0.0, 0.0};
  params.dt = 1.0;
  const Plan plan = make_plan(params);
  ASSERT_EQ(plan.robots.size(), 1000u);
  PlanSampler sampler(plan);
  for (std::size_t k = 0; k < plan.times.size(); ++k) {
    const std::vector<ReferenceState>& states = sampler.at(plan.times[k]);
    for (std::size_t r = 1; r < states.size(); ++r) {
      const double depth = static_cast<double>(r);
      EXPECT_NEAR(states[r].x, states[0].x - 3.0 * depth, 1e-9) << r;
      EXPECT_NEAR(states[r].y, 0.5 * depth, 1e-9) << r;
      EXPECT_EQ(states[r].heading, 0.0) << r;
      EXPECT_EQ(states[r].omega, 0.0) << r;
      EXPECT_NEAR(states[r].v, states[0].v, 1e-12) << r;
    }
  }
  EXPECT_TRUE(plan.refusals().empty());
}

// The parents-first order of the old passes over the list (place every follower whose leader is placed,
// again until all are), O(followers × depth): formation_followers' order must be the same.
std::vector<std::string> passes_order(const std::vector<FollowerSpec>& followers) {
  std::vector<std::string> ordered;
  std::set<std::string> placed{std::string(kLeaderName)};
  while (ordered.size() < followers.size()) {
    for (const FollowerSpec& follower : followers) {
      if (placed.contains(follower.name) || !placed.contains(follower.parent)) continue;
      ordered.push_back(follower.name);
      placed.insert(follower.name);
    }
  }
  return ordered;
}

TEST(TreeFrames, ParentsComeFirstInTheOrderOfRepeatedPassesAtAnyDepth) {
  std::mt19937 random(99);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<FollowerSpec> followers = random_tree(random, 5 + static_cast<std::size_t>(trial) * 7, 2 + trial, 4.0);
    std::shuffle(followers.begin(), followers.end(), random);
    FormationParams formation;
    formation.shape = FormationShape::custom;
    formation.followers = followers;
    std::vector<std::string> names;
    for (const FollowerSpec& follower : formation_followers(formation)) names.push_back(follower.name);
    EXPECT_EQ(names, passes_order(followers)) << trial;
  }
  // Listed from the tail: 2000 levels, each found in one walk.
  std::vector<FollowerSpec> reversed = chain(2000, {-1.0, 0.0});
  std::reverse(reversed.begin(), reversed.end());
  FormationParams formation;
  formation.shape = FormationShape::custom;
  formation.followers = reversed;
  const std::vector<FollowerSpec> ordered = formation_followers(formation);
  ASSERT_EQ(ordered.size(), 2000u);
  for (std::size_t i = 0; i < ordered.size(); ++i) EXPECT_EQ(ordered[i].name, "c" + std::to_string(i));
}

TEST(TreeFrames, ACycleBelowADeepChainNamesEveryFollowerItStrands) {
  FormationParams formation;
  formation.shape = FormationShape::custom;
  formation.followers = chain(3, {-1.0, 0.0});
  formation.followers.push_back({"x", {-1.0, 0.0}, "y"});
  formation.followers.push_back({"y", {-1.0, 0.0}, "x"});
  formation.followers.push_back({"z", {-1.0, 0.0}, "y"});
  test_support::expect_parameter_message([&] { static_cast<void>(formation_followers(formation)); },
                                         "formation.followers",
                                         "the leaders of x, y, z form a cycle: every chain of leaders must end at "
                                         "\"leader\"");
}

}  // namespace
}  // namespace formation
