#pragma once
// Where each follower sits in its leader's frame (paper section 2.5, eq 18 and 20, in the REP 103
// frame of docs/design.md, defect 5: x forward, y left).

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "formation/core/enum_names.hpp"
#include "formation/core/parameters.hpp"

namespace formation {

/// The formation leader's robot name; no follower may take it.
inline constexpr std::string_view kLeaderName = "leader";

/// A robot's name becomes a CSV field, a DDS topic and a ROS 2 node name: a ROS 2 name token.
inline constexpr std::size_t kMaxRobotNameLength = 64;
inline constexpr std::string_view kRobotNameRule =
    "a robot name is a letter, then letters, digits or '_', at most 64 characters (a ROS 2 name token)";

/// Whether `name` follows kRobotNameRule.
[[nodiscard]] bool is_robot_name(std::string_view name);

/// The distributed runtime's simulated world process; no robot may take its name.
inline constexpr std::string_view kWorldProcessName = "world";

enum class FormationShape {
  triangle,  ///< the paper's equilateral triangle of side d: followers `left` and `right`
  line,      ///< abreast: followers alternately left and right of the leader, `spacing` apart
  column,    ///< single file behind the leader
  wedge,     ///< a V opening backwards, pairs of followers at 30° behind the leader
  diamond,   ///< leader at the front, `left`, `right` and `rear`
  grid,      ///< rows of `columns` robots behind the leader's row
  custom,    ///< the explicit list in `followers`
};

[[nodiscard]] std::string to_string(FormationShape shape);

inline constexpr EnumName<FormationShape> kFormationShapeNames[]{
    {FormationShape::triangle, "triangle"}, {FormationShape::line, "line"},       {FormationShape::column, "column"},
    {FormationShape::wedge, "wedge"},       {FormationShape::diamond, "diamond"}, {FormationShape::grid, "grid"},
    {FormationShape::custom, "custom"}};

/// The most followers a custom formation may list, and kMaxCount those a generated shape may have: a
/// swarm this size plans in seconds.
inline constexpr std::size_t kMaxFollowers = 10000;
inline constexpr int kMaxCount = 50000;

struct FollowerSpec {
  std::string name;
  Eigen::Vector2d offset{Eigen::Vector2d::Zero()};  ///< m, in the frame of `parent`
  std::string parent{kLeaderName};                  ///< the robot whose pose this one follows
};

/// Whether the planner changes the formation's shape by itself where it does not fit (docs/design.md,
/// "Reshaping").
enum class ReshapeMode {
  off,        ///< only the listed formation.transitions
  automatic,  ///< also to formation.narrow where the shape would clip an obstacle and the narrow one does not
};

[[nodiscard]] std::string to_string(ReshapeMode mode);

inline constexpr EnumName<ReshapeMode> kReshapeModeNames[]{{ReshapeMode::off, "off"},
                                                           {ReshapeMode::automatic, "auto"}};

/// A shape the formation changes to: the places of the leader's own followers in the leader's frame. A
/// follower of a follower keeps its offset in its parent's frame and moves with its parent.
struct ShapeSpec {
  enum class Kind {
    formation,  ///< the formation's own offsets (formation.shape): back to the start
    column,     ///< single file behind the leader, formation.spacing apart
    line,       ///< abreast, formation.spacing apart
    listed,     ///< `places`
  };
  Kind kind{Kind::column};
  std::vector<Eigen::Vector2d> places;  ///< listed: one [x, y] per follower of the leader, m (x forward, y left)
};

/// One change of shape: it starts when the leader reaches arc length `at_s`, or waypoint `at_waypoint`.
struct TransitionSpec {
  std::optional<double> at_s;              ///< m along the leader's path
  std::optional<std::size_t> at_waypoint;  ///< index in leader.waypoints
  ShapeSpec shape;
};

/// At most this many transitions, and followers of the leader in a formation that changes shape: the
/// assignment of followers to places is O(n³) (Hungarian), 2·10⁷ steps at this size.
inline constexpr std::size_t kMaxTransitions = 100;
inline constexpr std::size_t kMaxReshapeFollowers = 256;

struct FormationParams {
  FormationShape shape{FormationShape::triangle};
  double side{10.0};                    ///< d of eq (18)/(20), m (triangle, diamond)
  double spacing{5.0};                  ///< m between neighbours (line, column, wedge, grid)
  int count{2};                         ///< followers (line, column, wedge, grid)
  int columns{3};                       ///< robots per row (grid)
  std::vector<FollowerSpec> followers;  ///< custom shape only
  std::vector<TransitionSpec> transitions;  ///< changes of shape along the leader's path, in order
  /// s over which a transition moves each follower to its new place; a quintic in time, at rest at both ends.
  /// 10 s takes the default triangle into a column at 1 m/s within the default wheel limits.
  double transition_time{10.0};
  ReshapeMode reshape{ReshapeMode::off};
  ShapeSpec narrow;  ///< the shape reshape: auto switches to (a column by default)

  static const std::vector<Key<FormationParams>>& keys();
  /// Throws ParameterError naming the key, e.g. "formation.side".
  void validate(const std::string& prefix = "formation") const;
};

/// The followers of a formation, with their offsets and leaders; validated (unique names, known
/// leaders, no cycles: every chain of leaders ends at `leader`).
[[nodiscard]] std::vector<FollowerSpec> formation_followers(const FormationParams& params);

/// The followers ordered so that each comes after its own leader. Throws ParameterError on an
/// unknown leader, a duplicate name or a cycle. O(followers log followers) at any depth.
[[nodiscard]] std::vector<FollowerSpec> order_parents_first(const std::vector<FollowerSpec>& followers,
                                                            const std::string& prefix = "formation.followers");

}  // namespace formation
