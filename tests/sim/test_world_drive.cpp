// The world's robots and the step responses of the report (Fig. 12–15) run one wheel driver: a robot of
// the World commanded a velocity step from rest moves exactly as simulate_step_response says.

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "formation/drive/step_response.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/world.hpp"

namespace formation {
namespace {

void expect_world_matches_step(StepKind kind, double magnitude, WheelControlMode mode) {
  Scenario scenario;
  scenario.wheels = mode;
  scenario.sim.odometry_noise = 0.0;
  constexpr double kDuration = 2.0;  // s, a whole number of steps
  const StepResponse expected =
      simulate_step_response(scenario.motor.simulated_drive(scenario.robot.wheel_base), scenario.wheel_driver(), kind,
                             magnitude, scenario.sim.dt, kDuration);
  World world(scenario, {"leader"}, {Pose2{}});
  const VelocityCommand command =
      kind == StepKind::linear ? VelocityCommand{magnitude, 0.0} : VelocityCommand{0.0, magnitude};
  // The step response shortens its last step to land on `duration`; 2 − 199·0.01 differs from 0.01 in its
  // last bit, so the last sample is left out.
  for (std::size_t k = 1; k + 1 < expected.time.size(); ++k) {
    world.set_command(0, command);
    world.advance(expected.time[k - 1]);
    // Same driver, same motors, same step: the same numbers, not merely close ones.
    EXPECT_EQ(world.body(0).v, expected.linear_velocity[k]) << "t = " << expected.time[k];
    EXPECT_EQ(world.body(0).omega, expected.angular_velocity[k]) << "t = " << expected.time[k];
  }
}

TEST(WorldDrive, LinearStepWithPidIsTheStepResponse) {
  expect_world_matches_step(StepKind::linear, 1.0, WheelControlMode::pid);
}

TEST(WorldDrive, AngularStepWithoutPidIsTheStepResponse) {
  expect_world_matches_step(StepKind::angular, 0.5, WheelControlMode::feedforward_only);
}

}  // namespace
}  // namespace formation
