#pragma once
// A scenario is a value: every parameter of a plan and a run, each with its default and unit. The
// defaults reproduce the paper's setting (DESIGN item 8).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "formation/angles.hpp"
#include "formation/formation_shape.hpp"
#include "formation/path.hpp"

namespace formation {

struct LeaderParams {
  Pose2 start{0.0, 0.0, deg_to_rad(30.0)};    ///< m, m, rad (the paper's Fig. 5: θ1 = 30°)
  Pose2 goal{100.0, 40.0, deg_to_rad(80.0)};  ///< m, m, rad (θ2 = 80°)
  PathKind path{PathKind::cubic};
  double max_speed{1.0};   ///< V_max, m/s
  double max_accel{0.25};  ///< a_max, m/s²

  void validate(const std::string& prefix = "leader") const;
};

struct RobotParams {
  double wheel_base{0.5};       ///< l, m
  double max_wheel_speed{2.5};  ///< m/s, for every wheel of every robot

  void validate(const std::string& prefix = "robot") const;
};

struct SimParams {
  double dt{0.01};  ///< s, the sampling and control step

  void validate(const std::string& prefix = "sim") const;
};

struct Scenario {
  LeaderParams leader;
  RobotParams robot;
  FormationParams formation;
  SimParams sim;

  /// Validates every part; throws ParameterError naming the key.
  void validate() const;
};

}  // namespace formation
