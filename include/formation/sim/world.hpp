#pragma once
// The physical side of a run: every robot's body, wheel motors and wheel PIDs (paper section 2.4),
// its wheel encoders and its UWB tag, and the faults that the scenario injects. On real robots this
// is the robots' own hardware and drivers.

#include <random>
#include <string>
#include <vector>

#include "formation/core/kinematics.hpp"
#include "formation/drive/wheel_driver.hpp"
#include "formation/localization/uwb.hpp"
#include "formation/sim/scenario.hpp"

namespace formation {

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

  /// advance() in two parts, for robots advanced in parallel: each robot's body (calls for different robots
  /// may run at the same time), then, once all are done, the faults due in (t, t + dt].
  void advance_robot(std::size_t robot);
  void apply_faults(double t);

  /// Encoder speeds of each wheel (true speed plus Gaussian noise from the robot's own generator), m/s.
  /// Calls for different robots may run at the same time, as may ranges() and advance_robot().
  [[nodiscard]] WheelSpeeds odometry(std::size_t robot);

  /// UWB ranges from the robot's tag to the anchors alive at time t, with the outliers due at t.
  [[nodiscard]] std::vector<RangeMeasurement> ranges(std::size_t robot, double t);

  [[nodiscard]] const RobotBody& body(std::size_t robot) const { return bodies_.at(robot); }
  [[nodiscard]] std::size_t size() const noexcept { return bodies_.size(); }
  [[nodiscard]] const std::vector<std::string>& names() const noexcept { return names_; }

 private:
  const Scenario& scenario_;
  std::vector<std::string> names_;
  DifferentialDrive drive_;
  WheelDriverParams driver_;
  std::vector<RobotBody> bodies_;
  std::vector<UwbRanger> rangers_;
  std::vector<std::mt19937_64> encoder_rngs_;  ///< one per robot, so that robots can be stepped in parallel
  std::vector<bool> pushed_;
};

}  // namespace formation
