#include "formation/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>

namespace formation {

World::World(const Scenario& scenario, const std::vector<std::string>& names, const std::vector<Pose2>& initial_poses)
    : scenario_(scenario),
      names_(names),
      drive_(scenario.motor.simulated_drive(scenario.robot.wheel_base), scenario.sim.dt),
      driver_(scenario.wheel_driver()),
      pushed_(scenario.faults.pushes.size(), false) {
  if (names.size() != initial_poses.size()) throw std::invalid_argument("World: one name per initial pose");
  for (std::size_t i = 0; i < initial_poses.size(); ++i) {
    RobotBody body;
    body.pose = initial_poses[i];
    bodies_.push_back(body);
    // One generator per robot, so that adding a robot leaves the others' ranges unchanged.
    rangers_.emplace_back(scenario.uwb, scenario.sim.seed * 1000003ULL + i);
    encoder_rngs_.emplace_back((scenario.sim.seed ^ 0x5eed'0dd0'e7c0'de00ULL) + 0x9e37'79b9'7f4a'7c15ULL * i);
  }
}

void World::set_command(std::size_t robot, const VelocityCommand& command) { bodies_.at(robot).command = command; }

void World::advance(double t) {
  for (std::size_t robot = 0; robot < bodies_.size(); ++robot) advance_robot(robot);
  apply_faults(t);
}

void World::advance_robot(std::size_t robot) {
  const double dt = scenario_.sim.dt;
  RobotBody& body = bodies_[robot];
  const WheelSpeeds setpoint = wheel_speeds(body.command.v, body.command.omega, scenario_.robot.wheel_base);
  const Eigen::Vector2d voltages =
      wheel_driver_step(driver_, body.driver, setpoint, drive_.wheel_linear_speeds(body.drive), dt);
  const double v0 = drive_.linear_velocity(body.drive);
  const double omega0 = drive_.angular_velocity(body.drive);
  body.drive = drive_.advance(body.drive, voltages);
  body.v = drive_.linear_velocity(body.drive);
  body.omega = drive_.angular_velocity(body.drive);
  const Eigen::Vector2d wheels = drive_.wheel_linear_speeds(body.drive);
  body.wheels = {wheels.x(), wheels.y()};
  // The speeds change smoothly within a step (the motors' lag); their mean moves the body along an arc.
  const ArcStep arc = unicycle_arc_step({body.pose.x, body.pose.y, body.pose.heading}, 0.5 * (v0 + body.v),
                                        0.5 * (omega0 + body.omega), dt);
  body.pose = {arc.pose.x(), arc.pose.y(), arc.pose.z()};
}

void World::apply_faults(double t) {
  const double dt = scenario_.sim.dt;
  const auto& pushes = scenario_.faults.pushes;
  for (std::size_t i = 0; i < pushes.size(); ++i) {
    if (!pushed_[i] && pushes[i].time <= t + dt) {
      for (std::size_t r = 0; r < names_.size(); ++r) {
        if (names_[r] == pushes[i].robot) {
          bodies_[r].pose.x += pushes[i].displacement.x();
          bodies_[r].pose.y += pushes[i].displacement.y();
        }
      }
      pushed_[i] = true;
    }
  }
}

WheelSpeeds World::odometry(std::size_t robot) {
  const RobotBody& body = bodies_.at(robot);
  const double sigma = scenario_.sim.odometry_noise;
  if (sigma <= 0.0) return body.wheels;
  std::normal_distribution<double> noise(0.0, sigma);
  std::mt19937_64& rng = encoder_rngs_[robot];
  const double left = body.wheels.left + noise(rng);
  return {left, body.wheels.right + noise(rng)};
}

std::vector<RangeMeasurement> World::ranges(std::size_t robot, double t) {
  // std::vector<bool> is not contiguous, so the flags live in a plain array.
  const std::size_t anchors = scenario_.uwb.anchors.size();
  const auto alive = std::make_unique<bool[]>(anchors);
  std::fill_n(alive.get(), anchors, true);
  for (const AnchorFailure& failure : scenario_.faults.anchor_failures) {
    if (failure.time <= t) alive[failure.anchor] = false;
  }
  double outliers = scenario_.uwb.outlier_probability;
  for (const OutlierBurst& burst : scenario_.faults.outliers) {
    if (t >= burst.start && t < burst.end) outliers = burst.probability;
  }
  UwbRanger& ranger = rangers_.at(robot);
  static_cast<void>(ranger.set_outlier_probability(outliers));  // validated with the scenario
  const RobotBody& body = bodies_.at(robot);
  const std::span<const bool> alive_flags(alive.get(), anchors);
  if (scenario_.uwb.tags.empty()) return ranger.measure({body.pose.x, body.pose.y}, alive_flags);
  // Several tags (uwb.tags): each ranges from where the body's true pose puts it.
  std::vector<RangeMeasurement> out;
  const double c = std::cos(body.pose.heading);
  const double s = std::sin(body.pose.heading);
  for (std::size_t i = 0; i < scenario_.uwb.tags.size(); ++i) {
    const Eigen::Vector3d& t = scenario_.uwb.tags[i];
    const Eigen::Vector3d tag(body.pose.x + c * t.x() - s * t.y(), body.pose.y + s * t.x() + c * t.y(), t.z());
    const std::vector<RangeMeasurement> ranges = ranger.measure_tag(tag, i, alive_flags);
    out.insert(out.end(), ranges.begin(), ranges.end());
  }
  return out;
}

}  // namespace formation
