#pragma once
// The planner: a function of the scenario that returns every robot's reference over time (the
// paper's whole section 2 except the controllers). Pure math, no I/O. A plan is the leader's trajectory
// and each robot's place in the formation; a reference is evaluated when asked for, so a plan's memory
// grows with its robots, not with its duration.

#include <array>
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "formation/core/enum_names.hpp"
#include "formation/planning/follower.hpp"
#include "formation/planning/obstacles.hpp"
#include "formation/planning/planning_params.hpp"
#include "formation/planning/reshape.hpp"
#include "formation/planning/trajectory.hpp"

namespace formation {

enum class ViolationKind {
  wheel_speed,  ///< a wheel would exceed robot.max_wheel_speed
  reverse,      ///< the robot would have to drive backwards (docs/design.md, defect 7)
  wheel_accel,  ///< a wheel would accelerate faster than robot.max_wheel_accel
};

inline constexpr EnumName<ViolationKind> kViolationKindNames[]{{ViolationKind::wheel_speed, "wheel_speed"},
                                                               {ViolationKind::reverse, "reverse"},
                                                               {ViolationKind::wheel_accel, "wheel_accel"}};

[[nodiscard]] std::string to_string(ViolationKind kind);

/// A limit that a robot's reference breaks: when it first does, and how badly at worst.
struct Violation {
  ViolationKind kind{ViolationKind::wheel_speed};
  double first_time_s{0.0};
  double first_value{0.0};  ///< the offending value at first_time_s (m/s, or m/s² for wheel_accel)
  double worst_time_s{0.0};
  double worst_value{0.0};
  double limit{0.0};

  [[nodiscard]] std::string describe(const std::string& robot) const;
};

/// Where a robot's reference came nearest an obstacle or the arena's wall, or first broke its clearance.
struct ClearancePoint {
  double time_s{0.0};
  Eigen::Vector2d position{Eigen::Vector2d::Zero()};  ///< the robot's centre, m
  double distance_m{0.0};   ///< signed distance from the centre to the obstacle's edge (negative inside)
  double clearance_m{0.0};  ///< distance_m − robot.radius: the room its footprint keeps
  std::string to;           ///< the obstacle's name, obstacles[i], or "the arena's wall"
};

/// A robot's clearance over the plan, when the scenario has obstacles or an arena.
struct RobotClearance {
  ClearancePoint least;                  ///< the smallest clearance (the first of equal ones)
  std::optional<ClearancePoint> breach;  ///< the first sample below robot.clearance; none when it keeps it

  /// "f1: comes within 0.4 m of rock at t = 12 s ..., closer than robot.radius + robot.clearance = 0.8 m; ...".
  [[nodiscard]] std::string describe(const std::string& robot, double required_m) const;
};

struct RobotPlan {
  std::string name;
  Eigen::Vector2d offset{Eigen::Vector2d::Zero()};  ///< in the frame of `parent`; zero for the leader
  std::string parent;                               ///< the robot it follows; empty for the formation's leader
  std::optional<std::size_t> parent_index;          ///< index of `parent` in Plan::robots; none for the leader
  double max_speed{0.0};                            ///< max |v| over the plan, m/s
  double max_wheel_speed{0.0};                      ///< max |wheel speed| over the plan, m/s
  std::vector<Violation> violations;
  std::optional<RobotClearance> clearance;  ///< with obstacles or an arena only
  /// Its offset over time when the formation changes shape (formation.transitions, reshape: auto); a
  /// constant schedule means `offset` throughout.
  OffsetSchedule schedule;

  /// `schedule`, or the constant `offset` where it does not move: what the robot's agent follows.
  [[nodiscard]] OffsetSchedule offsets() const { return schedule.constant() ? OffsetSchedule(offset) : schedule; }

  /// Within its wheel limits (what time scaling can fix); the obstacles are the plan's refusals too.
  [[nodiscard]] bool feasible() const noexcept { return violations.empty(); }
};

/// A change of the formation's shape as planned: every follower of the leader moves to its place in `shape`
/// over [start_s, end_s].
struct PlannedTransition {
  double start_s{0.0};
  double end_s{0.0};
  double at_s_m{0.0};  ///< the leader's arc length at start_s
  std::string shape;   ///< formation, column, line or listed
};

/// The closest approach of two robots over the plan.
struct Separation {
  std::string a;
  std::string b;
  double time_s{0.0};
  double distance_m{0.0};
};

/// What automatic time scaling did (leader.time_scaling: auto).
struct TimeScalingResult {
  bool applied{false};  ///< the trapezoidal plan broke a limit and the speed was lowered
  double original_duration_s{0.0};
  int iterations{0};
};

struct Plan {
  PlanningParams params;
  LeaderTrajectory leader;
  TimeGrid times;                       ///< s, every params.dt from 0, the last exactly at the duration
  std::vector<RobotPlan> robots;        ///< the leader first, then each follower after its own parent
  std::vector<FollowerSpec> followers;  ///< in the order of robots[1…]
  Separation closest;                   ///< of any two robots' references
  TimeScalingResult time_scaling;
  std::shared_ptr<const ObstacleField> obstacles;  ///< params.obstacles indexed; null without obstacles or arena
  std::vector<PlannedTransition> transitions;      ///< in time order; empty for a rigid formation

  [[nodiscard]] const Path& path() const noexcept { return leader.arc().path(); }
  [[nodiscard]] const MotionProfile& profile() const noexcept { return leader.profile(); }
  /// Why the plan cannot be driven: every violation, a closest approach below robot.min_separation and
  /// every robot that comes closer to an obstacle than its clearance, each naming the robots, the time and
  /// the limit. Empty for a plan that can be driven.
  [[nodiscard]] std::vector<std::string> refusals() const;
  /// No refusals: what every command that drives a plan requires (unless told to allow it).
  [[nodiscard]] bool is_drivable() const { return refusals().empty(); }
  /// Index of the robot named `name` in `robots`, if there is one.
  [[nodiscard]] std::optional<std::size_t> index_of(const std::string& name) const;
  /// Index of the robot that robots[robot] follows; none for the formation's leader.
  [[nodiscard]] std::optional<std::size_t> parent_of(std::size_t robot) const;
  /// The robots that follow robots[robot], in plan order.
  [[nodiscard]] std::vector<std::size_t> children_of(std::size_t robot) const;
  /// Hops from robots[robot] to the formation's leader along the chain of parents (0 for the leader).
  [[nodiscard]] std::size_t depth_of(std::size_t robot) const;
  /// Every follower follows the leader (no follower follows a follower).
  [[nodiscard]] bool flat() const;
};

/// How far a long computation is: the fraction done of its current pass, and its work units so far
/// (robot-samples, weighted as plan_work.hpp's cost model weighs them).
using PlanProgress = std::function<void(double fraction, double robot_samples)>;

/// Plans the formation's motion. Throws ParameterError for invalid parameters, a path outside its domain or a
/// transition that cannot be driven (beyond the path, overlapping another, ending after the leader arrives, or
/// bringing two robots closer than robot.min_separation).
/// `progress` (optional) is called about 100 times per pass over the samples (one, or one per time
/// scaling iteration).
[[nodiscard]] Plan make_plan(const PlanningParams& params, const PlanProgress& progress = {});

/// The boundary check of every command that drives a plan: throws std::runtime_error listing
/// plan.refusals() (and how to get past them) unless the plan is drivable or `allow_infeasible` is set.
void require_drivable(const Plan& plan, bool allow_infeasible);

/// The signed distance from robots[robot]'s reference at time t to the nearest obstacle or arena wall, and
/// which; {+infinity, kNone} for a plan without obstacles or arena.
[[nodiscard]] ObstacleDistance obstacle_distance_at(const Plan& plan, std::size_t robot, double t);

/// The exact reference of robots[robot] at any time; after the plan's end, its final pose at rest.
[[nodiscard]] ReferenceState reference_at(const Plan& plan, std::size_t robot, double t);

/// The motion of robots[robot]'s frame at time t: position, velocity, acceleration, heading, ω and its
/// rate α; what a robot tells its own followers. After the plan's end, at rest at its final pose.
[[nodiscard]] FrameMotion frame_motion_at(const Plan& plan, std::size_t robot, double t);

/// frame_motion_at(plan, r, t) of every robot r that has followers, all at once: each robot's frame made
/// once, from its parent's, O(robots) however deep the tree. The other entries are zero motion.
[[nodiscard]] std::vector<FrameMotion> parent_frames_at(const Plan& plan, double t);

/// Every robot's reference at one time after another, in O(robots) memory: the leader's frame is computed
/// once per time and shared by its followers, as the frames of a tree's inner robots are by theirs. Its
/// arc-length inversion starts from the previous time's (ArcLengthCursor): times in order cost a short
/// step each, and any time gives reference_at's values to within 1e-9 m.
class PlanSampler {
 public:
  explicit PlanSampler(const Plan& plan);
  PlanSampler(Plan&&) = delete;  // it keeps a reference
  ~PlanSampler();

  /// reference_at(plan, r, t) of every robot r (to the cursor's rounding), indexed like Plan::robots; valid
  /// until the next call.
  [[nodiscard]] const std::vector<ReferenceState>& at(double t);

  /// at(t) in parts, for several threads: prepare(t) samples the leader and makes a tree's frames; then
  /// fill(begin, end) makes the references of robots [begin, end), at once from several threads for
  /// disjoint ranges, and those covering every robot give references() at(t)'s bits.
  void prepare(double t);
  void fill(std::size_t begin, std::size_t end);
  [[nodiscard]] const std::vector<ReferenceState>& references() const noexcept { return references_; }

  /// The frames of followers' trees computed by every call so far (tree_frames_per_sample per call).
  [[nodiscard]] std::size_t frames() const noexcept;

  /// parent_frames_at(plan, t) at the t of the last at(t), read off the frames that call made, when
  /// 0 ≤ t ≤ the plan's duration and some follower follows a follower; false (and `frames` untouched) otherwise.
  [[nodiscard]] bool parent_frames(std::vector<FrameMotion>& frames) const;

 private:
  class Tree;  // the frames of a tree's robots at one time, made once each
  const Plan& plan_;
  ArcLengthCursor cursor_;  // the leader's inversion, warm-started from the previous time
  std::vector<ReferenceState> references_;
  std::unique_ptr<Tree> tree_;  // none for a formation whose followers all follow the leader
  double last_t_{-1.0};         // of the last at(t) or prepare(t); none yet
  LeaderSample leader_;         // at last_t_, clamped to the plan
};

/// What a plan pass (feasibility, closest approach, clearance) reads of every robot at one time after another:
/// PlanSampler's t, x, y, v, omega, v_left and v_right, the rest of each ReferenceState zero. It differs from
/// PlanSampler in how, not in what: the leader's u from an ArcLengthSpline instead of the warm Newton
/// inversion, each frame turned by the unit vector of its p' instead of (cos, sin) of an atan2, and no
/// heading, curvature or acceleration made. Positions agree to 1e-9 m, and speeds to 1e-9 m/s (relative above
/// 1 m/s) for the leader, its followers and theirs; further down a tree both samplers' speeds carry the
/// rounding of θ'' differenced at each level, up to 300 times more per level (tests/planning/test_plan). Made
/// by make_plan's passes that lower no time-scaling limits, whose limits become the plan.
class PassSampler {
 public:
  /// `block_trees`: a tree of followers whose robots keep constant offsets is made for a block of samples at
  /// once (the same bits); false makes it one sample at a time, what the blocks are tested against.
  explicit PassSampler(const Plan& plan, bool block_trees = true);
  PassSampler(Plan&&) = delete;  // it keeps a reference
  ~PassSampler();

  /// Indexed like Plan::robots; valid until the next call.
  [[nodiscard]] const std::vector<ReferenceState>& at(double t);

  /// at(plan.times[k]) for k in order (any order works; in order costs least).
  [[nodiscard]] const std::vector<ReferenceState>& sample(std::size_t k);

  /// The frames of followers' trees computed by every call so far, as PlanSampler::frames counts them.
  [[nodiscard]] std::size_t frames() const noexcept;

 private:
  class Tree;
  static constexpr std::size_t kBlock = 16;  // samples computed at once
  // The leader at each sample of a block: its profile, its point and curvature (its reference), its frame
  // along s (position, unit tangent, κ, dκ/ds).
  struct Block {
    std::array<double, kBlock> t, clamped, s, v, a, x, y, d1x, d1y, d2x, d2y, d3x, d3y, curvature;
    std::array<double, kBlock> fx, fy, tx, ty, kappa, kappa_rate, omega, v_left, v_right;
  };
  // A follower at a fixed place in the leader's frame at one sample of the block.
  struct RigidState {
    double x, y, v, omega, v_left, v_right;
  };
  // Computes the block of `count` samples at times time_of(0 … count − 1).
  template <typename TimeOf>
  void fill(std::size_t count, const TimeOf& time_of);
  // Every robot's state at sample j of the block.
  [[nodiscard]] const std::vector<ReferenceState>& emit(std::size_t j);

  const Plan& plan_;
  ArcLengthSpline spline_;
  std::size_t hint_{0};  // the spline's piece of the previous time
  std::vector<ReferenceState> states_;
  // How each follower is sampled: at a fixed place in the leader's frame, at a moving one, or in a tree.
  enum class Kind : unsigned char { rigid, moving, tree };
  std::vector<Kind> kinds_;
  std::vector<std::size_t> rigid_;        // the followers at fixed places in the leader's frame
  std::vector<RigidState> rigid_states_;  // by rigid follower, then sample of the block
  // Each path segment's coefficients of its derivatives of order 0 … 3, by order and power of u.
  using Derivatives = std::array<std::array<Eigen::Vector2d, 6>, 4>;
  std::vector<Derivatives> derivatives_;
  int degree_{3};  // the path's highest power of u, at least 3
  // The path's point and derivatives at each u of the block.
  template <int kDegree>
  void points(const std::array<double, kBlock>& u, std::size_t count);
  Block block_{};
  std::size_t first_{0};  // the plan sample the block starts at
  std::size_t count_{0};
  std::unique_ptr<Tree> tree_;  // none for a formation whose followers all follow the leader
};

/// reference_at(plan, r, t) of every robot r at once: each robot's frame made once, O(robots) at any depth.
[[nodiscard]] std::vector<ReferenceState> references_at(const Plan& plan, double t);

/// paper_velocity_at(plan, r, k) of every robot r at sample after sample (k in order costs one
/// references_at per sample): what plan.csv's `*_paper` columns need, O(robots) per sample at any depth.
class PaperSampler {
 public:
  explicit PaperSampler(const Plan& plan);
  PaperSampler(Plan&&) = delete;  // it keeps a reference

  /// Indexed like Plan::robots; valid until the next call.
  [[nodiscard]] const std::vector<PaperVelocity>& at(std::size_t k);

 private:
  struct Window {
    std::size_t sample{static_cast<std::size_t>(-1)};
    std::vector<Eigen::Vector2d> positions;
  };
  [[nodiscard]] const std::vector<Eigen::Vector2d>& positions(std::size_t j);
  const Plan& plan_;
  std::array<Window, 4> windows_;  // samples k − 2 … k + 1
  std::vector<PaperVelocity> velocities_;
};

/// The paper's velocities of robots[robot] at plan sample k: eq 10–14 for the leader; eq 22–25 for a
/// follower, from its reference positions at samples k − 1, k and k + 1 (the last sample reuses the
/// previous radius, the first has none: zero).
[[nodiscard]] PaperVelocity paper_velocity_at(const Plan& plan, std::size_t robot, std::size_t k);

/// Sample by sample, the limits one robot's reference breaks (docs/design.md, defect 7).
class ViolationTracker {
 public:
  explicit ViolationTracker(const RobotParams& limits) : limits_(limits) {}
  /// The next sample, in time order.
  void add(const ReferenceState& state);
  /// What the samples added so far break, in the order of ViolationKind.
  [[nodiscard]] std::vector<Violation> violations() const;

 private:
  RobotParams limits_;
  bool started_{false};  // the previous sample's time and wheel speeds, once there is one
  double previous_t_{0.0};
  double previous_left_{0.0};
  double previous_right_{0.0};
  std::array<std::optional<Violation>, 3> found_;  // by ViolationKind
};

/// The limits a robot's sampled reference breaks: a ViolationTracker fed every state.
[[nodiscard]] std::vector<Violation> find_violations(const std::vector<ReferenceState>& states,
                                                     const RobotParams& robot);

/// Wheel accelerations (left, right) between successive samples, m/s²; the first sample's is zero.
[[nodiscard]] std::vector<WheelSpeeds> wheel_accelerations(const std::vector<ReferenceState>& states);

/// The closest approach of any two robots' references at the plan's samples. Of equal distances, the pair
/// first in plan order, and its first time. The leader and its own followers are one rigid body, whose
/// distances are those at t = 0; pairs with any other robot are checked at every sample, the candidates
/// found by a neighbour list over a uniform grid (core/proximity.hpp): O(robots) per sample, not O(robots²).
[[nodiscard]] Separation closest_approach(const Plan& plan);

}  // namespace formation
