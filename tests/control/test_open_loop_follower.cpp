// The paper's follower on a robot (open_loop_follower.hpp, eq 22–25): chords between successive desired
// positions, checked against the closed form of a parent moving straight and against a brute-force
// integration of the commands it gives.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "formation/control/open_loop_follower.hpp"
#include "formation/core/angles.hpp"
#include "formation/planning/follower.hpp"

namespace formation {
namespace {

constexpr double kDt = 0.01;    // s, control step
constexpr double kRate = 10.0;  // Hz, the turn rate (as at 10 Hz broadcasts)
constexpr double kMinChord = 0.5;

FrameBroadcast straight(double t, double speed, double heading) {
  return {t, {speed * t * std::cos(heading), speed * t * std::sin(heading), heading}, speed, 0.0, 0.0, 0.0};
}

TEST(OpenLoopFollower, ChordSpeedAndHeadingOfAStraightParent) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> heading(-std::numbers::pi, std::numbers::pi);
  std::uniform_real_distribution<double> speed(0.5, 2.0);
  for (int trial = 0; trial < 50; ++trial) {
    const double theta = heading(rng);
    const double v = speed(rng);
    const Eigen::Vector2d offset(-8.66, 5.0);
    OpenLoopFollower follower(offset, kMinChord, kRate);
    // A chord of v·Δt ≥ min_chord needs Δt = 1 s at the slowest speed: broadcast every second.
    follower.on_parent_state(straight(0.0, v, theta), false, theta);
    EXPECT_EQ(follower.command(kDt).v, 0.0) << "before any chord the follower has nowhere to go";
    follower.on_parent_state(straight(1.0, v, theta), false, theta);
    const VelocityCommand command = follower.command(kDt);
    // The desired point moves with the parent (a rigid offset on a straight line): the chord's speed is
    // v and its heading the parent's, which the follower already has.
    EXPECT_NEAR(command.v, v, 1e-12);
    EXPECT_NEAR(command.omega, 0.0, 1e-9);
  }
}

TEST(OpenLoopFollower, ShortChordsAreNotDifferentiated) {
  OpenLoopFollower follower(Eigen::Vector2d(-5.0, 0.0), kMinChord, kRate);
  follower.on_parent_state(straight(0.0, 1.0, 0.0), false, 0.0);
  // 0.1 m per broadcast: four broadcasts stay below the 0.5 m chord, the fifth completes it.
  for (int k = 1; k <= 4; ++k) {
    follower.on_parent_state(straight(0.1 * k, 1.0, 0.0), false, 0.0);
    EXPECT_EQ(follower.command(kDt).v, 0.0) << k;
  }
  follower.on_parent_state(straight(0.5, 1.0, 0.0), false, 0.0);
  EXPECT_NEAR(follower.command(kDt).v, 1.0, 1e-12);
}

TEST(OpenLoopFollower, NeverDrivesFurtherThanTheDesiredPointMoved) {
  OpenLoopFollower follower(Eigen::Vector2d(-5.0, 0.0), kMinChord, kRate);
  follower.on_parent_state(straight(0.0, 1.0, 0.0), false, 0.0);
  follower.on_parent_state(straight(1.0, 1.0, 0.0), false, 0.0);  // one 1 m chord, then the parent goes silent
  double driven = 0.0;
  for (int k = 0; k < 500; ++k) {
    const VelocityCommand command = follower.command(kDt);
    follower.advance(command, kDt);
    driven += command.v * kDt;
  }
  EXPECT_NEAR(driven, 1.0, 1e-9);
}

TEST(OpenLoopFollower, TurnsToTheChordHeadingWithoutOvershoot) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> angle(-3.0, 3.0);
  for (int trial = 0; trial < 50; ++trial) {
    const double start = angle(rng);
    const double target = angle(rng);
    OpenLoopFollower follower(Eigen::Vector2d::Zero(), kMinChord, kRate);
    follower.on_parent_state({0.0, {0.0, 0.0, target}, 0.0, 0.0, 0.0, 0.0}, false, start);
    follower.on_parent_state({1.0, {std::cos(target), std::sin(target), target}, 1.0, 0.0, 0.0, 0.0}, false, start);
    // Integrate the commanded turn by brute force: it must end on the chord's heading and never pass it.
    double heading = start;
    const double initial_gap = wrap_angle(target - start);
    for (int k = 0; k < 200; ++k) {
      const VelocityCommand command = follower.command(kDt);
      follower.advance(command, kDt);
      heading = wrap_angle(heading + command.omega * kDt);
      const double gap = wrap_angle(target - heading);
      EXPECT_GE(gap * initial_gap, -1e-12) << "turned past the chord's heading at step " << k;
      EXPECT_LE(std::abs(gap), std::abs(initial_gap) + 1e-12);
    }
    EXPECT_NEAR(wrap_angle(target - heading), 0.0, 1e-9) << start << " -> " << target;
  }
}

TEST(OpenLoopFollower, StartsAfreshAfterAGap) {
  OpenLoopFollower follower(Eigen::Vector2d(-5.0, 0.0), kMinChord, kRate);
  follower.on_parent_state(straight(0.0, 1.0, 0.0), false, 0.0);
  follower.on_parent_state(straight(1.0, 1.0, 0.0), false, 0.0);
  ASSERT_GT(follower.command(kDt).v, 0.0);
  // The parent was silent past the failsafe's timeout and reappears far away: no chord across the gap.
  follower.on_parent_state(straight(20.0, 1.0, 0.0), true, 0.0);
  EXPECT_EQ(follower.command(kDt).v, 0.0);
}

}  // namespace
}  // namespace formation
