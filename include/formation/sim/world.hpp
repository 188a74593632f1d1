#pragma once
// The physical side of a run: every robot's body, wheel motors and wheel PIDs (paper section 2.4),
// its wheel encoders and its UWB tag, and the faults that the scenario injects. On real robots this
// is the robots' own hardware and drivers.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "formation/core/kinematics.hpp"
#include "formation/drive/wheel_driver.hpp"
#include "formation/localization/uwb.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/world_kernels.hpp"

namespace formation {

/// One robot's physical state, as World::body() reads it from the World's arrays.
struct RobotBody {
  Pose2 pose;               ///< true pose
  DriveState drive;         ///< motor currents and wheel rates
  WheelDriverState driver;  ///< the wheel PIDs and the setpoint held over the last step
  VelocityCommand command;  ///< the last (v, ω) received
  WheelSpeeds wheels;       ///< true wheel ground speeds, m/s
  double v{0.0};            ///< true body speed, m/s
  double omega{0.0};        ///< true yaw rate, rad/s
};

class World {
 public:
  /// One body per initial pose, seeded from scenario.sim.seed. Throws ParameterError on an invalid
  /// scenario (the drive's parameters).
  World(const Scenario& scenario, const std::vector<std::string>& names, const std::vector<Pose2>& initial_poses);
  World(Scenario&&, const std::vector<std::string>&, const std::vector<Pose2>&) = delete;  // it keeps a reference

  /// The wheel drivers' setpoint: v_left/right = v ∓ ω·l/2.
  void set_command(std::size_t robot, const VelocityCommand& command);

  /// Advances every robot by sim.dt from time t: wheel PIDs (or feedforward only) on the encoders,
  /// the exact motor model, the body's motion along an arc; then the faults due in (t, t + dt].
  void advance(double t);

  /// advance() in two parts, for robots advanced in parallel: the bodies of robots [begin, end) (one
  /// robot, or a range stepped by the data-parallel kernels: the same bits either way; calls for disjoint
  /// ranges may run at the same time), then, once all are done, the faults due in (t, t + dt], which
  /// also ends the step.
  void advance_robot(std::size_t robot);
  void advance_robots(std::size_t begin, std::size_t end);
  void apply_faults(double t);
  /// Whether apply_faults(t) would push a robot: a push not made yet whose time is at most t + dt.
  [[nodiscard]] bool push_due(double t) const noexcept;

  /// Encoder speeds of each wheel (true speed plus Gaussian noise, counter-based: the robot, the step,
  /// the seed), m/s; the same for one robot or for robots [begin, end) into out[0 .. end − begin).
  /// Calls may run at the same time, as may ranges() and advance_robots() for other robots.
  [[nodiscard]] WheelSpeeds odometry(std::size_t robot) const;
  void odometry(std::size_t begin, std::size_t end, std::span<WheelSpeeds> out) const;

  /// UWB ranges from the robot's tags to the anchors alive at time t, with the outliers due at t: the
  /// distances of robots [begin, end) computed at once, the draws counter-based (the robot, the step,
  /// the anchor's place in the step), so that one robot or a range of them gives the same ranges, into
  /// out[0 .. end − begin) (cleared first).
  [[nodiscard]] std::vector<RangeMeasurement> ranges(std::size_t robot, double t);
  void ranges(std::size_t begin, std::size_t end, double t, std::span<std::vector<RangeMeasurement>> out);

  /// The robot's state, gathered from the arrays. Calls may run at the same time, as may the calls above
  /// for other robots.
  [[nodiscard]] RobotBody body(std::size_t robot) const;
  /// What a run samples of body() at every step: the true pose, speeds and wheel ground speeds, read
  /// without the rest of the state.
  struct Motion {
    Pose2 pose;
    double v{0.0};
    double omega{0.0};
    WheelSpeeds wheels;
  };
  [[nodiscard]] Motion motion(std::size_t robot) const noexcept {
    const kernels::RobotArrays& r = robots_;
    return {{r.x[robot], r.y[robot], r.heading[robot]},
            r.v[robot],
            r.omega[robot],
            {r.wheels_left[robot], r.wheels_right[robot]}};
  }
  [[nodiscard]] std::size_t size() const noexcept { return robots_.size(); }
  /// Steps ended by apply_faults() since construction: the encoders' noise counter.
  [[nodiscard]] std::uint64_t steps() const noexcept { return steps_; }
  [[nodiscard]] const std::vector<std::string>& names() const noexcept { return names_; }

 private:
  const Scenario& scenario_;
  std::vector<std::string> names_;
  kernels::DriveConstants drive_;
  kernels::RobotArrays robots_;
  std::vector<UwbRanger> rangers_;
  std::vector<bool> pushed_;
  std::uint64_t steps_{0};
};

}  // namespace formation
