#include "formation/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

namespace formation {

namespace {

// Refuses a robot index the world does not have, naming the call, the index and how many robots there are.
void require_robot(std::size_t robot, std::size_t robots, const char* call) {
  if (robot >= robots) {
    throw std::out_of_range(std::string(call) + ": robot " + std::to_string(robot) + " of a world of " +
                            std::to_string(robots) + " robots (indices below " + std::to_string(robots) + ")");
  }
}

// World::ranges' working arrays, kept from call to call: it runs at every ranging step for every range
// of robots. One set per thread, since calls for disjoint ranges run at the same time.
struct RangeScratch {
  std::unique_ptr<bool[]> alive;  // std::vector<bool> is not contiguous
  std::size_t alive_size = 0;
  std::vector<double> sin, cos, tag_x, tag_y, distances, noise, loss, outlier, magnitude, robot_distances;
  std::vector<UwbDraws> draws;
};

}  // namespace

World::World(const Scenario& scenario, const std::vector<std::string>& names, const std::vector<Pose2>& initial_poses)
    : scenario_(scenario),
      names_(names),
      drive_(DifferentialDrive(scenario.motor.simulated_drive(scenario.robot.wheel_base), scenario.sim.dt),
             scenario.wheel_driver()),
      pushed_(scenario.faults.pushes.size(), false) {
  if (names.size() != initial_poses.size()) throw std::invalid_argument("World: one name per initial pose");
  robots_.resize(initial_poses.size());
  // Reserved: growing would copy every ranger (2.7 kB each) and hold two arrays of them at once.
  rangers_.reserve(initial_poses.size());
  for (std::size_t i = 0; i < initial_poses.size(); ++i) {
    robots_.x[i] = initial_poses[i].x;
    robots_.y[i] = initial_poses[i].y;
    robots_.heading[i] = initial_poses[i].heading;
    // A ranger per robot keeps its round robin and outlier probability; its draws are the World's
    // counter-based ones (ranges()), so its own generator's seed is never used.
    rangers_.emplace_back(scenario.uwb, 0);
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

RobotBody World::body(std::size_t robot) const {
  require_robot(robot, robots_.size(), "World::body");
  const kernels::RobotArrays& r = robots_;
  const Motion motion = this->motion(robot);
  RobotBody body;
  body.pose = motion.pose;
  body.v = motion.v;
  body.omega = motion.omega;
  body.wheels = motion.wheels;
  body.drive.current = {r.current_left[robot], r.current_right[robot]};
  body.drive.wheel_rate = {r.rate_left[robot], r.rate_right[robot]};
  body.driver.left = {r.integral_left[robot], r.previous_left[robot], r.derivative_left[robot],
                      r.primed_left[robot] != 0.0};
  body.driver.right = {r.integral_right[robot], r.previous_right[robot], r.derivative_right[robot],
                       r.primed_right[robot] != 0.0};
  body.driver.setpoint = {r.held_left[robot], r.held_right[robot]};
  body.command = {r.command_v[robot], r.command_omega[robot]};
  return body;
}

bool World::push_due(double t) const noexcept {
  const auto& pushes = scenario_.faults.pushes;
  for (std::size_t i = 0; i < pushes.size(); ++i) {
    if (!pushed_[i] && pushes[i].time <= t + scenario_.sim.dt) return true;
  }
  return false;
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
  require_robot(robot, robots_.size(), "World::odometry");
  WheelSpeeds out;
  odometry(robot, robot + 1, std::span(&out, 1));
  return out;
}

void World::odometry(std::size_t begin, std::size_t end, std::span<WheelSpeeds> out) const {
  kernels::encoder_speeds(robots_, scenario_.sim.seed, scenario_.sim.odometry_noise, steps_, begin, end, out);
}

std::vector<RangeMeasurement> World::ranges(std::size_t robot, double t) {
  require_robot(robot, robots_.size(), "World::ranges");
  std::vector<RangeMeasurement> out;
  ranges(robot, robot + 1, t, std::span(&out, 1));
  return out;
}

void World::ranges(std::size_t begin, std::size_t end, double t, std::span<std::vector<RangeMeasurement>> out) {
  end = std::min({end, robots_.size(), begin + out.size()});
  if (begin >= end) return;
  const std::size_t count = end - begin;
  const UwbParams& uwb = scenario_.uwb;
  const std::size_t anchors = uwb.anchors.size();
  thread_local RangeScratch scratch;
  if (scratch.alive_size < anchors) {
    scratch.alive = std::make_unique<bool[]>(anchors);
    scratch.alive_size = anchors;
  }
  bool* const alive = scratch.alive.get();
  std::fill_n(alive, anchors, true);
  for (const AnchorFailure& failure : scenario_.faults.anchor_failures) {
    if (failure.time <= t) alive[failure.anchor] = false;
  }
  const std::span<const bool> alive_flags(alive, anchors);
  double outliers = uwb.outlier_probability;
  for (const OutlierBurst& burst : scenario_.faults.outliers) {
    if (t >= burst.start && t < burst.end) outliers = burst.probability;
  }
  for (std::size_t r = 0; r < count; ++r) {
    out[r].clear();
    static_cast<void>(rangers_[begin + r].set_outlier_probability(outliers));  // validated with the scenario
  }
  const std::span<const double> x(&robots_.x[begin], count);
  const std::span<const double> y(&robots_.y[begin], count);
  // Several tags (uwb.tags): each ranges from where the body's true pose puts it.
  std::vector<double>& sin = scratch.sin;
  std::vector<double>& cos = scratch.cos;
  if (!uwb.tags.empty()) {
    sin.resize(count);
    cos.resize(count);
    kernels::sin_cos(std::span<const double>(&robots_.heading[begin], count), sin, cos);
  }
  // One array per anchor, each over the robots: distances, then the draws. The normals come in pairs, an
  // anchor of even index and the next one.
  const std::size_t pairs = (anchors + 1) / 2;
  const auto slice = [count](std::vector<double>& array, std::size_t i) {
    return std::span(array).subspan(i * count, count);
  };
  for (std::vector<double>* array : {&scratch.tag_x, &scratch.tag_y}) array->resize(count);
  for (std::vector<double>* array : {&scratch.distances, &scratch.loss, &scratch.outlier, &scratch.magnitude})
    array->resize(anchors * count);
  const std::span<double> tag_x(scratch.tag_x), tag_y(scratch.tag_y);
  scratch.noise.resize(2 * pairs * count);
  scratch.robot_distances.resize(anchors);
  scratch.draws.resize(anchors);
  const std::uint64_t seed = scenario_.sim.seed;
  const std::size_t tags = std::max<std::size_t>(1, uwb.tags.size());
  for (std::size_t tag = 0; tag < tags; ++tag) {
    double z = uwb.tag_height;
    if (uwb.tags.empty()) {
      std::copy(x.begin(), x.end(), tag_x.begin());
      std::copy(y.begin(), y.end(), tag_y.begin());
    } else {
      const Eigen::Vector3d& offset = uwb.tags[tag];
      for (std::size_t r = 0; r < count; ++r) {
        tag_x[r] = x[r] + cos[r] * offset.x() - sin[r] * offset.y();
        tag_y[r] = y[r] + sin[r] * offset.x() + cos[r] * offset.y();
      }
      z = offset.z();
    }
    for (std::size_t a = 0; a < anchors; ++a)
      kernels::anchor_distances(tag_x, tag_y, z, uwb.anchors[a], slice(scratch.distances, a));
    for (std::size_t p = 0; p < pairs; ++p) {
      kernels::normal_pairs(seed, kernels::NoiseStream::uwb_noise, steps_, tag * pairs + p, begin,
                            slice(scratch.noise, 2 * p), slice(scratch.noise, 2 * p + 1));
    }
    for (std::size_t a = 0; a < anchors; ++a) {
      kernels::uniforms(seed, kernels::NoiseStream::uwb_events, steps_, tag * anchors + a, begin,
                        slice(scratch.loss, a), slice(scratch.outlier, a), slice(scratch.magnitude, a));
    }
    for (std::size_t r = 0; r < count; ++r) {
      for (std::size_t a = 0; a < anchors; ++a) {
        const std::size_t i = a * count + r;
        scratch.robot_distances[a] = scratch.distances[i];
        scratch.draws[a] = {scratch.loss[i], scratch.noise[i], scratch.outlier[i], scratch.magnitude[i]};
      }
      rangers_[begin + r].measure_tag(tag, alive_flags, scratch.robot_distances, scratch.draws, out[r]);
    }
  }
}

}  // namespace formation
