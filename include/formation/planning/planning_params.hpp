#pragma once
// What the planner needs, and nothing else: the leader's start, goal and limits, the robots' wheel limits
// and the formation. The plan is a function of these (make_plan); the scenario file maps onto them.

#include <string>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/core/enum_names.hpp"
#include "formation/core/kinematics.hpp"
#include "formation/core/parameters.hpp"
#include "formation/planning/formation_shape.hpp"
#include "formation/planning/obstacles.hpp"
#include "formation/planning/path.hpp"

namespace formation {

enum class TimeScaling {
  none,       ///< the trapezoidal profile as planned; an infeasible plan is refused
  automatic,  ///< lower the leader's speed where the path needs it, so that every robot stays within its limits
};

[[nodiscard]] std::string to_string(TimeScaling scaling);

inline constexpr EnumName<TimeScaling> kTimeScalingNames[]{{TimeScaling::none, "none"},
                                                           {TimeScaling::automatic, "auto"}};

/// The most waypoints a route may have: beyond, a list is a typo or generated nonsense.
inline constexpr std::size_t kMaxWaypoints = 1000;

struct LeaderParams {
  Pose2 start{0.0, 0.0, deg_to_rad(30.0)};    ///< m, m, rad (the paper's Fig. 5: θ1 = 30°)
  Pose2 goal{100.0, 40.0, deg_to_rad(80.0)};  ///< m, m, rad (θ2 = 80°)
  PathKind path{PathKind::cubic};
  double max_speed{1.0};            ///< V_max, m/s
  double max_accel{0.25};           ///< a_max, m/s²
  std::vector<Waypoint> waypoints;  ///< poses between start and goal (hermite and quintic paths)
  TimeScaling time_scaling{TimeScaling::none};

  /// The keys under `leader`: start, goal, path, limits, waypoints (at most kMaxWaypoints), time scaling.
  static const std::vector<Key<LeaderParams>>& keys();
  void validate(const std::string& prefix = "leader") const;
};

/// The limits every robot of the formation shares.
struct RobotParams {
  double wheel_base{0.5};       ///< l, m
  double max_wheel_speed{2.5};  ///< m/s, for every wheel of every robot
  double max_wheel_accel{1.0};  ///< m/s², for every wheel of every robot
  double min_separation{1.0};   ///< m: a plan whose robots come closer is refused; closer in a run, a near miss
  double radius{0.3};           ///< m, each robot's footprint: two closer than 2·radius in a run collide
  double clearance{0.0};        ///< m a footprint keeps from every obstacle and the arena's walls in a plan

  static const std::vector<Key<RobotParams>>& keys();
  void validate(const std::string& prefix = "robot") const;
};

/// The most work units a plan, or a run, may compute unless the user raises it: robot-samples of a plan and
/// robot-steps of a run, with what else they cost weighted in (docs/design.md, "The cost model": about 25 s
/// of planning, 8 minutes of a run on one thread).
inline constexpr double kDefaultMaxSamples = 1e9;

struct PlanningParams {
  LeaderParams leader;
  RobotParams robot;
  FormationParams formation;
  double dt{0.01};                         ///< s between the plan's samples, the same as the simulator's control step
  double max_samples{kDefaultMaxSamples};  ///< work units the plan may compute: refused beyond, before the work
  ObstacleParams obstacles;                ///< what every robot's path must keep clear of (none by default)

  /// Validates every part; throws ParameterError naming the key ("leader.max_speed", "dt").
  void validate() const;
};

}  // namespace formation
