#pragma once
// A scenario is a value: every parameter of a plan and a run, each with its default and unit. The
// defaults reproduce the paper's setting (DESIGN item 8).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "formation/angles.hpp"
#include "formation/formation_shape.hpp"
#include "formation/motor.hpp"
#include "formation/path.hpp"
#include "formation/pose_ekf.hpp"
#include "formation/tracking.hpp"
#include "formation/uwb.hpp"
#include "formation/wheel_pid.hpp"

namespace formation {

enum class TimeScaling {
  none,  ///< the trapezoidal profile as planned; an infeasible plan is refused
  automatic,  ///< lower the leader's speed where the path needs it, so that every robot stays within its limits
};

[[nodiscard]] std::string to_string(TimeScaling scaling);

struct LeaderParams {
  Pose2 start{0.0, 0.0, deg_to_rad(30.0)};    ///< m, m, rad (the paper's Fig. 5: θ1 = 30°)
  Pose2 goal{100.0, 40.0, deg_to_rad(80.0)};  ///< m, m, rad (θ2 = 80°)
  PathKind path{PathKind::cubic};
  double max_speed{1.0};   ///< V_max, m/s
  double max_accel{0.25};  ///< a_max, m/s²
  std::vector<Waypoint> waypoints;  ///< poses between start and goal (hermite and quintic paths)
  TimeScaling time_scaling{TimeScaling::none};

  void validate(const std::string& prefix = "leader") const;
};

struct RobotParams {
  double wheel_base{0.5};       ///< l, m
  double max_wheel_speed{2.5};  ///< m/s, for every wheel of every robot
  double max_wheel_accel{1.0};  ///< m/s², for every wheel of every robot
  double min_separation{1.0};   ///< m: a plan whose robots come closer is refused

  void validate(const std::string& prefix = "robot") const;
};

struct SimParams {
  double dt{0.01};                  ///< s, the sampling and control step
  std::optional<double> duration;   ///< s; default: the plan's duration plus settle_time
  double settle_time{15.0};         ///< s simulated after the plan ends, when duration is not set
  std::uint64_t seed{1};            ///< seeds every random generator of a run

  void validate(const std::string& prefix = "sim") const;
};

/// The motors: the nominal model the controllers are designed for, and how far the simulated ones
/// differ from it (paper section 2.4).
struct MotorConfig {
  MotorParams nominal;
  MotorMismatch left_mismatch{kLeftMotorMismatch};
  MotorMismatch right_mismatch{kRightMotorMismatch};
  double body_mass{12.0};   ///< kg
  double yaw_inertia{0.6};  ///< kg·m²

  /// The simulated drive: the nominal motors with their mismatches, on a robot of `wheel_base`.
  [[nodiscard]] DriveParams simulated_drive(double wheel_base) const;
  /// The drive the controllers believe in.
  [[nodiscard]] DriveParams nominal_drive(double wheel_base) const;
  void validate(const std::string& prefix = "motor") const;
};

enum class ControlMode {
  closed_loop,  ///< feedforward plus feedback on the estimated pose; followers from the leader's estimate
  open_loop,    ///< the paper: reference speeds only; followers' speeds by eq 22–25 from the leader's UWB poses
};

[[nodiscard]] std::string to_string(ControlMode mode);

struct ControlParams {
  ControlMode mode{ControlMode::closed_loop};
  TrackingGains gains;
  WheelControlMode wheels{WheelControlMode::pid};
  double odometry_noise{0.01};  ///< m/s, standard deviation of each wheel encoder's speed
  double leader_timeout{0.5};   ///< s without a leader state before a follower brakes to a stop
  double max_decel{0.5};        ///< m/s², braking when the leader is lost
  /// m; open_loop followers differentiate their desired positions over chords at least this long
  double open_loop_min_chord{0.5};

  void validate(const std::string& prefix = "control") const;
};

/// A robot displaced by `displacement` (m, world frame) at `time` (s).
struct PushFault {
  std::string robot;
  double time{0.0};
  Eigen::Vector2d displacement{Eigen::Vector2d::Zero()};
};

/// Anchor `anchor` (index into uwb.anchors) stops answering at `time`.
struct AnchorFailure {
  std::size_t anchor{0};
  double time{0.0};
};

/// From `start` to `end` (s) each range is an outlier with `probability`.
struct OutlierBurst {
  double start{0.0};
  double end{0.0};
  double probability{0.0};
};

struct FaultParams {
  std::vector<PushFault> pushes;
  std::vector<AnchorFailure> anchor_failures;
  std::vector<OutlierBurst> outliers;
  double recovery_tolerance{0.05};  ///< m: recovered once the error is back within this for recovery_hold
  double recovery_hold{1.0};        ///< s

  void validate(const std::string& prefix = "faults") const;
};

/// Four anchors 3 m high around the default scenario's area (the default path dips to y ≈ −44 m).
[[nodiscard]] UwbParams default_uwb();

/// The robots are placed at their start poses and know them to a few centimetres and a degree.
[[nodiscard]] EkfParams default_ekf();

struct Scenario {
  LeaderParams leader;
  RobotParams robot;
  FormationParams formation;
  SimParams sim;
  UwbParams uwb{default_uwb()};
  MotorConfig motor;
  WheelPidGains pid;
  ControlParams control;
  EkfParams ekf{default_ekf()};
  FaultParams faults;

  /// Validates every part; throws ParameterError naming the key.
  void validate() const;
};

}  // namespace formation
