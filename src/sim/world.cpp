#include "formation/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>

namespace formation {

World::World(const Scenario& scenario, const std::vector<std::string>& names, const std::vector<Pose2>& initial_poses)
    : scenario_(scenario),
      names_(names),
      drive_(DifferentialDrive(scenario.motor.simulated_drive(scenario.robot.wheel_base), scenario.sim.dt),
             scenario.wheel_driver()),
      bodies_(initial_poses.size()),
      pushed_(scenario.faults.pushes.size(), false) {
  if (names.size() != initial_poses.size()) throw std::invalid_argument("World: one name per initial pose");
  robots_.resize(initial_poses.size());
  for (std::size_t i = 0; i < initial_poses.size(); ++i) {
    robots_.x[i] = initial_poses[i].x;
    robots_.y[i] = initial_poses[i].y;
    robots_.heading[i] = initial_poses[i].heading;
    // One generator per robot, so that adding a robot leaves the others' ranges unchanged.
    rangers_.emplace_back(scenario.uwb, scenario.sim.seed * 1000003ULL + i);
  }
}

void World::set_command(std::size_t robot, const VelocityCommand& command) {
  robots_.command_v.at(robot) = command.v;
  robots_.command_omega[robot] = command.omega;
}

void World::advance(double t) {
  advance_robots(0, robots_.size());
  apply_faults(t);
}

void World::advance_robot(std::size_t robot) { advance_robots(robot, robot + 1); }

void World::advance_robots(std::size_t begin, std::size_t end) { kernels::advance_robots(drive_, robots_, begin, end); }

const RobotBody& World::body(std::size_t robot) const {
  const kernels::RobotArrays& r = robots_;
  RobotBody& body = bodies_.at(robot);
  body.pose = {r.x[robot], r.y[robot], r.heading[robot]};
  body.drive.current = {r.current_left[robot], r.current_right[robot]};
  body.drive.wheel_rate = {r.rate_left[robot], r.rate_right[robot]};
  body.driver.left = {r.integral_left[robot], r.previous_left[robot], r.derivative_left[robot],
                      r.primed_left[robot] != 0.0};
  body.driver.right = {r.integral_right[robot], r.previous_right[robot], r.derivative_right[robot],
                       r.primed_right[robot] != 0.0};
  body.driver.setpoint = {r.held_left[robot], r.held_right[robot]};
  body.command = {r.command_v[robot], r.command_omega[robot]};
  body.wheels = {r.wheels_left[robot], r.wheels_right[robot]};
  body.v = r.v[robot];
  body.omega = r.omega[robot];
  return body;
}

void World::apply_faults(double t) {
  const double dt = scenario_.sim.dt;
  const auto& pushes = scenario_.faults.pushes;
  for (std::size_t i = 0; i < pushes.size(); ++i) {
    if (!pushed_[i] && pushes[i].time <= t + dt) {
      for (std::size_t r = 0; r < names_.size(); ++r) {
        if (names_[r] == pushes[i].robot) {
          robots_.x[r] += pushes[i].displacement.x();
          robots_.y[r] += pushes[i].displacement.y();
        }
      }
      pushed_[i] = true;
    }
  }
  ++steps_;
}

WheelSpeeds World::odometry(std::size_t robot) const {
  if (robot >= robots_.size()) throw std::out_of_range("World::odometry: no such robot");
  WheelSpeeds out;
  odometry(robot, robot + 1, std::span(&out, 1));
  return out;
}

void World::odometry(std::size_t begin, std::size_t end, std::span<WheelSpeeds> out) const {
  kernels::encoder_speeds(robots_, scenario_.sim.seed, scenario_.sim.odometry_noise, steps_, begin, end, out);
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
  const double x = robots_.x.at(robot);
  const double y = robots_.y[robot];
  const std::span<const bool> alive_flags(alive.get(), anchors);
  if (scenario_.uwb.tags.empty()) return ranger.measure({x, y}, alive_flags);
  // Several tags (uwb.tags): each ranges from where the body's true pose puts it.
  std::vector<RangeMeasurement> out;
  const double c = std::cos(robots_.heading[robot]);
  const double s = std::sin(robots_.heading[robot]);
  for (std::size_t i = 0; i < scenario_.uwb.tags.size(); ++i) {
    const Eigen::Vector3d& t = scenario_.uwb.tags[i];
    const Eigen::Vector3d tag(x + c * t.x() - s * t.y(), y + s * t.x() + c * t.y(), t.z());
    const std::vector<RangeMeasurement> ranges = ranger.measure_tag(tag, i, alive_flags);
    out.insert(out.end(), ranges.begin(), ranges.end());
  }
  return out;
}

}  // namespace formation
