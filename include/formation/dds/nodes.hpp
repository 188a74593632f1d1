#pragma once
// The distributed runtime's processes. Each takes the same scenario and plans it itself.
//
//   world     simulates every robot's body, motors, encoders and UWB tag (World), publishes each step's
//             measurements and the clock, applies the commands it receives, and records the run.
//             On real robots it is replaced by the robots' own drivers.
//   leader    the formation leader's software (RobotAgent): pose estimate, tracking of the plan,
//             its state broadcast for its followers.
//   follower  a follower's software (RobotAgent): its reference from its leader's state, tracking,
//             the failsafe when the leader falls silent, and its own broadcast; one process may run
//             several followers (a component container of ROS 2 nodes on one participant).
//
// Lock-step protocol (one step every sim.dt of simulated time):
//   1. world → rt/<robot>/joint_states (every step), rt/<robot>/uwb/ranges (every ranging step),
//      then rt/clock. Each message is stamped with the step's simulation time.
//   2. A robot node answers a step once it has that step's encoders and, on a ranging step, its
//      ranges and (followers) its leader's state of the same step: it publishes rt/<robot>/leader_state
//      (ranging steps), rt/<robot>/cmd_vel, rt/<robot>/odom and last rt/<robot>/status.
//   3. The world advances when every live node has answered, or when the reply timeout passes; a node
//      that did not answer is not waited for again until it answers. With --rate > 0 nothing waits:
//      the world steps on the wall clock and each node answers each step's encoders with what it has. A robot without a command for
//      control.leader_timeout brakes to a stop within control.max_decel.
// The order of the computations within a step is the single-process simulator's, so a distributed
// run computes what `formation run` computes, whatever the wall-clock timing.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "formation/core/enum_names.hpp"
#include "formation/dds/link.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/scenario.hpp"

namespace formation::dds {

enum class Role { world, leader, follower };

[[nodiscard]] std::string to_string(Role role);

inline constexpr EnumName<Role> kRoleNames[]{
    {Role::world, "world"}, {Role::leader, "leader"}, {Role::follower, "follower"}};
[[nodiscard]] std::optional<Role> parse_role(std::string_view text);

struct NodeOptions {
  std::uint32_t domain{0};  ///< DDS domain id (ROS_DOMAIN_ID)
  /// The run this process belongs to (Participant): it hears only the processes of the same run (and
  /// ROS 2 nodes), so that two runs on one domain do not corrupt each other. `launch` gives each of its
  /// runs a new one; processes started by hand share the empty one unless given --run-id.
  std::string run_id;
  /// s of wall time a node waits for a message of the current step, per level of its leader chain;
  /// the world waits (depth + 1) times this for every live node's answer.
  double reply_timeout{0.5};
  /// Simulated s per wall s; 0 runs in lock step, as fast as the nodes answer. Above 0 every process
  /// follows the clock: the world steps on time and a node acts on the newest messages it has, neither
  /// waiting for a late one.
  double rate{0.0};
  LinkParams link;  ///< emulated loss and latency on every reader of the process (link.hpp); off by default
  double start_timeout{60.0};             ///< world: wall s to wait for every node before starting with those ready
  std::filesystem::path out_dir;          ///< world: the run's files; empty writes none
  bool write_report{true};                ///< world: also DIR/report.html, as `formation run`
  bool allow_infeasible{false};           ///< world: run a plan that `formation run` would refuse
  std::string title{"formation launch"};  ///< world: the report's title
  std::filesystem::path record;           ///< world: the run as rosbag2 MCAP (recording.hpp); empty records nothing
};

/// SIGINT, SIGTERM and SIGHUP set the stop flag that every loop checks (and are not fatal any more).
void install_stop_handlers();
[[nodiscard]] bool stop_requested() noexcept;
void request_stop() noexcept;

/// Exit codes of the node processes.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;     ///< the run could not complete (peers gone, DDS failure)
inline constexpr int kExitStopped = 130;  ///< stopped by SIGINT or SIGTERM

/// What the nodes cannot run: faults.silences (a node that stopped sending would hold its neighbours' every
/// step for --reply-timeout; formation run simulates them). Throws ParameterError naming the key.
void require_node_faults(const Scenario& scenario);

/// Runs the world until the run's end; writes the run's files (the rows `file`'s output keys select) to
/// options.out_dir. Logs to `log`.
int run_world(const io::ScenarioFile& file, const Plan& plan, const NodeOptions& options, std::ostream& log);

/// Runs the robots `robots` of the plan in `role` (leader: the plan's first robot, alone; follower: any
/// others, one or several) until the world's last step, all in this process on one DDS participant, each
/// its own ROS 2 node with its own topics (docs/dds.md, "Several robots in one process"). Throws
/// ParameterError naming --robot for a name that is not a robot of the plan, is named twice or does not
/// fit the role. Returns kExitFailed when any robot failed, else kExitStopped when any was stopped.
int run_robots(const Scenario& scenario, const Plan& plan, const std::vector<std::string>& robots, Role role,
               const NodeOptions& options, std::ostream& log);

/// One line of a node's log: "<wall time> <text>", flushed.
void log_line(std::ostream& log, const std::string& text);

}  // namespace formation::dds
