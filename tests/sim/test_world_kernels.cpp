// The World's data-parallel core (docs/design.md, "The data-parallel core"): robot by robot and in ranges it
// gives the same bits, on every instruction set the kernels are compiled for, and the physics of the
// drive layer's scalar functions.

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/world.hpp"
#include "formation/sim/world_kernels.hpp"
#include "support/expect_invalid_argument.hpp"
#include "support/seeded_trials.hpp"

namespace formation {
namespace {

constexpr std::size_t kRobots = 37;  // not a multiple of any vector width: the ranges end in single lanes
constexpr int kSteps = 150;

std::vector<Pose2> random_poses(std::mt19937_64& rng, std::size_t count) {
  std::uniform_real_distribution<double> place(-50.0, 50.0);
  std::uniform_real_distribution<double> heading(-std::numbers::pi, std::numbers::pi);
  std::vector<Pose2> poses;
  for (std::size_t i = 0; i < count; ++i) poses.push_back({place(rng), place(rng), heading(rng)});
  return poses;
}

// Commands up to beyond the rails (the clamps and the anti-windup), turning both ways.
VelocityCommand random_command(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> v(-3.0, 3.0);
  std::uniform_real_distribution<double> omega(-8.0, 8.0);
  return {v(rng), omega(rng)};
}

void append_bits(std::vector<std::uint64_t>& out, double value) { out.push_back(std::bit_cast<std::uint64_t>(value)); }

void append_body(std::vector<std::uint64_t>& out, const RobotBody& b) {
  for (const double value :
       {b.pose.x, b.pose.y, b.pose.heading, b.drive.current.x(), b.drive.current.y(), b.drive.wheel_rate.x(),
        b.drive.wheel_rate.y(), b.driver.left.integral, b.driver.left.previous_measurement,
        b.driver.left.filtered_derivative, b.driver.right.integral, b.driver.right.previous_measurement,
        b.driver.right.filtered_derivative, b.driver.setpoint.left, b.driver.setpoint.right, b.wheels.left,
        b.wheels.right, b.v, b.omega}) {
    append_bits(out, value);
  }
}

// Every robot's state and encoders at every step, as bits: robot by robot (the object API), or in random
// ranges of robots (the simulator's way).
std::vector<std::uint64_t> run_world(const Scenario& scenario, std::uint64_t seed, bool by_robot) {
  std::mt19937_64 rng(seed);
  std::vector<std::string> names;
  for (std::size_t i = 0; i < kRobots; ++i) names.push_back("r" + std::to_string(i));
  World world(scenario, names, random_poses(rng, kRobots));
  std::mt19937_64 splits(seed + 1);
  std::vector<std::uint64_t> bits;
  std::vector<WheelSpeeds> encoders(kRobots);
  for (int k = 0; k < kSteps; ++k) {
    for (std::size_t i = 0; i < kRobots; ++i) world.set_command(i, random_command(rng));
    std::size_t begin = 0;
    while (begin < kRobots) {
      const std::size_t end = by_robot ? begin + 1 : std::min(kRobots, begin + 1 + splits() % 20);
      if (by_robot) {
        encoders[begin] = world.odometry(begin);
      } else {
        world.odometry(begin, end, std::span(encoders).subspan(begin, end - begin));
      }
      begin = end;
    }
    for (const WheelSpeeds& e : encoders) {
      append_bits(bits, e.left);
      append_bits(bits, e.right);
    }
    std::vector<std::vector<RangeMeasurement>> ranges(kRobots);
    for (std::size_t first = 0; first < kRobots;) {
      const std::size_t end = by_robot ? first + 1 : std::min(kRobots, first + 1 + splits() % 20);
      if (by_robot) {
        ranges[first] = world.ranges(first, k * scenario.sim.dt);
      } else {
        world.ranges(first, end, k * scenario.sim.dt, std::span(ranges).subspan(first, end - first));
      }
      first = end;
    }
    for (const std::vector<RangeMeasurement>& robot : ranges) {
      bits.push_back(robot.size());
      for (const RangeMeasurement& range : robot) {
        bits.push_back(range.anchor);
        bits.push_back(range.tag);
        append_bits(bits, range.range_m);
      }
    }
    if (by_robot) {
      for (std::size_t i = 0; i < kRobots; ++i) world.advance_robot(i);
    } else {
      for (std::size_t first = 0; first < kRobots;) {
        const std::size_t end = std::min(kRobots, first + 1 + splits() % 20);
        world.advance_robots(first, end);
        first = end;
      }
    }
    world.apply_faults(k * scenario.sim.dt);
    for (std::size_t i = 0; i < kRobots; ++i) append_body(bits, world.body(i));
  }
  return bits;
}

// Noisy encoders, lost ranges and outliers; with `tags`, two tags on each robot.
Scenario noisy_scenario(WheelControlMode mode, bool tags = false) {
  Scenario scenario;
  scenario.wheels = mode;
  scenario.sim.odometry_noise = 0.05;
  scenario.uwb.loss_probability = 0.1;
  scenario.uwb.outlier_probability = 0.2;
  if (tags) scenario.uwb.tags = {{0.2, 0.1, 0.3}, {-0.2, -0.1, 0.4}};
  return scenario;
}

TEST(WorldKernels, RobotByRobotAndInRangesGiveTheSameBits) {
  for (const WheelControlMode mode : {WheelControlMode::pid, WheelControlMode::feedforward_only}) {
    for (const bool tags : {false, true}) {
      const Scenario scenario = noisy_scenario(mode, tags);
      for (const std::uint64_t seed : {1U, 2U}) {
        EXPECT_EQ(run_world(scenario, seed, true), run_world(scenario, seed, false))
            << to_string(mode) << (tags ? " two tags " : " ") << seed;
      }
    }
  }
}

// A robot the world does not have is refused by each per-robot call, naming the call, the index and the count.
TEST(WorldKernels, ARobotBeyondTheWorldIsRefusedByName) {
  const Scenario scenario;
  World world(scenario, {"a", "b"}, {Pose2{}, Pose2{1.0, 0.0, 0.0}});
  const auto message = [](const auto& call) {
    try {
      call();
    } catch (const std::out_of_range& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message([&] { static_cast<void>(world.body(2)); }), "World::body: robot 2 of a world of 2 robots (indices below 2)");
  EXPECT_EQ(message([&] { static_cast<void>(world.odometry(5)); }),
            "World::odometry: robot 5 of a world of 2 robots (indices below 2)");
  EXPECT_EQ(message([&] { static_cast<void>(world.ranges(2, 0.0)); }),
            "World::ranges: robot 2 of a world of 2 robots (indices below 2)");
}

TEST(WorldKernels, EveryInstructionSetGivesTheSameBits) {
  const Scenario scenario = noisy_scenario(WheelControlMode::pid);
  const std::vector<std::uint64_t> expected = run_world(scenario, 4, false);
  const std::vector<int64_t> targets = hwy::SupportedAndGeneratedTargets();
  ASSERT_GE(targets.size(), 2U) << "one instruction set only: nothing to compare";
  for (const int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    EXPECT_EQ(kernels::chosen_target(), hwy::TargetName(target));
    EXPECT_EQ(run_world(scenario, 4, false), expected) << hwy::TargetName(target);
    EXPECT_EQ(run_world(scenario, 4, true), expected) << hwy::TargetName(target);
  }
  hwy::SetSupportedTargetsForTest(0);
}

// The same physics as the drive layer's scalar functions and core's unicycle_arc_step (the same arc lanes):
// the drive and the pose to the last bit over the run.
TEST(WorldKernels, TheScalarDriveAndArcGiveTheSameMotion) {
  test_support::for_seeded_trials(5, 5, [](std::mt19937_64& rng, int) {
    Scenario scenario;
    scenario.sim.odometry_noise = 0.0;
    const DifferentialDrive drive(scenario.motor.simulated_drive(scenario.robot.wheel_base), scenario.sim.dt);
    const WheelDriverParams driver = scenario.wheel_driver();
    const Pose2 start = random_poses(rng, 1).front();
    World world(scenario, {"r"}, {start});
    RobotBody body;
    body.pose = start;
    for (int k = 0; k < 500; ++k) {
      const VelocityCommand command = random_command(rng);
      world.set_command(0, command);
      world.advance(k * scenario.sim.dt);
      const double dt = scenario.sim.dt;
      const Eigen::Vector2d voltages =
          wheel_driver_step(driver, body.driver, wheel_speeds(command.v, command.omega, scenario.robot.wheel_base),
                            drive.wheel_linear_speeds(body.drive), dt);
      const double v0 = drive.linear_velocity(body.drive);
      const double omega0 = drive.angular_velocity(body.drive);
      body.drive = drive.advance(body.drive, voltages);
      const double v = drive.linear_velocity(body.drive);
      const double omega = drive.angular_velocity(body.drive);
      const ArcStep arc =
          unicycle_arc_step({body.pose.x, body.pose.y, body.pose.heading}, 0.5 * (v0 + v), 0.5 * (omega0 + omega), dt);
      body.pose = {arc.pose.x(), arc.pose.y(), arc.pose.z()};
      const RobotBody& actual = world.body(0);
      ASSERT_EQ(actual.v, v) << "step " << k;
      ASSERT_EQ(actual.omega, omega) << "step " << k;
      ASSERT_EQ(actual.driver.left.integral, body.driver.left.integral) << "step " << k;
      ASSERT_EQ(actual.pose.x, body.pose.x) << "step " << k;
      ASSERT_EQ(actual.pose.y, body.pose.y) << "step " << k;
      ASSERT_EQ(actual.pose.heading, body.pose.heading) << "step " << k;
    }
  });
}

// A non-finite command is pid_step's invalid input: 0 V, the PIDs' memory kept, nothing non-finite.
TEST(WorldKernels, ANonFiniteCommandTurnsTheDriversOff) {
  Scenario scenario;
  World world(scenario, {"r"}, {Pose2{}});
  world.set_command(0, {1.0, 0.2});
  for (int k = 0; k < 20; ++k) world.advance(k * scenario.sim.dt);
  const RobotBody before = world.body(0);
  world.set_command(0, {std::numeric_limits<double>::quiet_NaN(), 0.0});
  world.advance(20 * scenario.sim.dt);
  const RobotBody& after = world.body(0);
  EXPECT_EQ(after.driver.left.integral, before.driver.left.integral);
  EXPECT_EQ(after.driver.right.previous_measurement, before.driver.right.previous_measurement);
  for (const double value : {after.pose.x, after.pose.y, after.pose.heading, after.v, after.omega}) {
    EXPECT_TRUE(std::isfinite(value));
  }
  // Unpowered, the motors' back-EMF through the armature brakes the wheels.
  EXPECT_LT(after.v, before.v);
}

TEST(WorldKernels, SineCosineAndLogarithmAgreeWithTheLibrary) {
  std::mt19937_64 rng(6);
  std::vector<double> x;
  std::uniform_real_distribution<double> angle(-20.0, 20.0);
  for (int i = 0; i < 20000; ++i) x.push_back(angle(rng));
  for (const double special : {0.0, -0.0, std::numbers::pi, -std::numbers::pi, std::numbers::pi / 4, 1e-300, 1e5})
    x.push_back(special);
  std::vector<double> sin(x.size()), cos(x.size());
  kernels::sin_cos(x, sin, cos);
  for (std::size_t i = 0; i < x.size(); ++i) {
    EXPECT_NEAR(sin[i], std::sin(x[i]), 3e-16) << x[i];
    EXPECT_NEAR(cos[i], std::cos(x[i]), 3e-16) << x[i];
  }
  std::vector<double> u;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int i = 0; i < 20000; ++i) u.push_back(std::ldexp(unit(rng) + 0.5, -static_cast<int>(rng() % 60)));
  for (const double special : {1.0, 0x1p-53, std::numbers::sqrt2, 0.5}) u.push_back(special);
  std::vector<double> log(u.size());
  kernels::natural_log(u, log);
  for (std::size_t i = 0; i < u.size(); ++i)
    EXPECT_NEAR(log[i], std::log(u[i]), 4.5e-16 * std::abs(std::log(u[i]))) << u[i];
}

// The accuracy the tracking law states: within one ulp of libm's (correctly rounded but for rare cases) on
// |x| ≤ 20 rad, and within 2e-30 absolute next to the zeros (the multiples of π/2 and their neighbours):
// the reduction's three parts of π/2 fall 8.5e-32 short of it, k·8.5e-32 ≤ 1.2e-30 there, many ulps of a tiny value.
TEST(WorldKernels, SineAndCosineAreWithinAnUlpOfTheLibraryOnTwentyRadians) {
  std::mt19937_64 rng(8);
  std::vector<double> x;
  std::uniform_real_distribution<double> angle(-20.0, 20.0);
  for (int i = 0; i < 50000; ++i) x.push_back(angle(rng));
  for (int k = -12; k <= 12; ++k) {
    const double multiple = k * std::numbers::pi / 2;
    for (const double near : {multiple, std::nextafter(multiple, 30.0), std::nextafter(multiple, -30.0)})
      x.push_back(near);
  }
  std::vector<double> sin(x.size()), cos(x.size());
  kernels::sin_cos(x, sin, cos);
  const auto ulp = [](double y) { return std::max(std::nextafter(std::abs(y), 2.0) - std::abs(y), 2e-30); };
  for (std::size_t i = 0; i < x.size(); ++i) {
    EXPECT_LE(std::abs(sin[i] - std::sin(x[i])), ulp(std::sin(x[i]))) << x[i];
    EXPECT_LE(std::abs(cos[i] - std::cos(x[i])), ulp(std::cos(x[i]))) << x[i];
  }
}

TEST(WorldKernels, NormalPairsAreStandardAndIndependentOfTheSplit) {
  constexpr std::size_t kCount = 100000;
  std::vector<double> first(kCount), second(kCount);
  kernels::normal_pairs(7, kernels::NoiseStream::encoders, 3, 0, 0, first, second);
  double sum = 0.0, squares = 0.0, product = 0.0;
  for (std::size_t i = 0; i < kCount; ++i) {
    sum += first[i] + second[i];
    squares += first[i] * first[i] + second[i] * second[i];
    product += first[i] * second[i];
  }
  const double n = 2.0 * kCount;
  // Five standard errors: the mean's 1/√n, the variance's √(2/n), the pairs' correlation's 1/√(n/2).
  EXPECT_NEAR(sum / n, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(squares / n, 1.0, 5.0 * std::sqrt(2.0 / n));
  EXPECT_NEAR(product / kCount, 0.0, 5.0 / std::sqrt(kCount));
  // Robot 1000's pair drawn alone is the 1000th of the array.
  std::vector<double> a(1), b(1);
  kernels::normal_pairs(7, kernels::NoiseStream::encoders, 3, 0, 1000, a, b);
  EXPECT_EQ(a[0], first[1000]);
  EXPECT_EQ(b[0], second[1000]);
  // Another step, stream or seed is another draw.
  kernels::normal_pairs(7, kernels::NoiseStream::uwb_noise, 3, 0, 1000, a, b);
  EXPECT_NE(a[0], first[1000]);
  kernels::normal_pairs(8, kernels::NoiseStream::encoders, 3, 0, 1000, a, b);
  EXPECT_NE(a[0], first[1000]);
}

// The counter-based ranges have the configured noise and loss: a robot at rest, ranged at every step.
TEST(WorldKernels, RangesHaveTheConfiguredNoiseAndLoss) {
  Scenario scenario;
  scenario.uwb.loss_probability = 0.3;
  scenario.uwb.outlier_probability = 0.0;
  const Pose2 at{1.0, 2.0, 0.5};
  World world(scenario, {"r"}, {at});
  const Eigen::Vector3d tag(at.x, at.y, scenario.uwb.tag_height);
  double sum = 0.0, squares = 0.0;
  std::size_t ranges = 0;
  constexpr int kSteps = 4000;
  for (int k = 0; k < kSteps; ++k) {
    for (const RangeMeasurement& range : world.ranges(0, k * scenario.sim.dt)) {
      const double error = range.range_m - (tag - scenario.uwb.anchors[range.anchor]).norm();
      sum += error;
      squares += error * error;
      ++ranges;
    }
    world.apply_faults(k * scenario.sim.dt);
  }
  const double n = static_cast<double>(ranges);
  const double sigma = scenario.uwb.range_noise_std;
  const double draws = static_cast<double>(kSteps * scenario.uwb.anchors.size());
  // Five standard errors each.
  EXPECT_NEAR(n / draws, 0.7, 5.0 * std::sqrt(0.21 / draws));
  EXPECT_NEAR(sum / n, 0.0, 5.0 * sigma / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(squares / n), sigma, 5.0 * sigma / std::sqrt(2.0 * n));
}

TEST(WorldKernels, MismatchedArraysAreRefused) {
  std::vector<double> x(3), y(2), z(3);
  test_support::expect_invalid_argument(
      [&] { kernels::normal_pairs(1, kernels::NoiseStream::encoders, 0, 0, 0, x, y); },
      "normal_pairs: two arrays of the same size");
  test_support::expect_invalid_argument([&] { kernels::sin_cos(x, y, z); }, "sin_cos: arrays of one size");
  test_support::expect_invalid_argument([&] { kernels::natural_log(x, y); }, "natural_log: arrays of one size");
}

}  // namespace
}  // namespace formation
