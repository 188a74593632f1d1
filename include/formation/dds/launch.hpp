#pragma once
// `formation launch`: the whole formation on this machine, one process per robot and one for the
// world, over DDS (on this host only, or seen by the network: NetworkMode). It shows their progress, writes the outputs of
// `formation run` (the world records them) and stops every process on completion, on SIGINT or
// SIGTERM, or as soon as any of them dies.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "formation/core/enum_names.hpp"
#include "formation/planning/plan.hpp"

namespace formation::dds {

/// Whom the processes' Cyclone DDS configuration reaches (docs/dds.md, "Networks").
enum class NetworkMode {
  loopback,  ///< config/cyclonedds-loopback.xml: discovery to 127.0.0.1 only, no multicast; nothing goes to another host
  host,      ///< config/cyclonedds-host.xml: multicast discovery on the default interface and lo, plus 127.0.0.1
};

[[nodiscard]] std::string to_string(NetworkMode mode);

inline constexpr EnumName<NetworkMode> kNetworkModeNames[]{{NetworkMode::loopback, "loopback"},
                                                           {NetworkMode::host, "host"}};
/// "loopback" or "host"; throws std::invalid_argument naming the value otherwise.
[[nodiscard]] NetworkMode parse_network_mode(std::string_view text);

struct LaunchOptions {
  std::string scenario_file;  ///< empty: the built-in default scenario
  std::filesystem::path out_dir{"formation-out"};
  std::optional<std::uint32_t> domain;         ///< default: ROS_DOMAIN_ID, else 0
  double rate{0.0};                            ///< simulated s per wall s; 0: as fast as the nodes answer
  double reply_timeout{0.5};                   ///< see NodeOptions::reply_timeout
  std::string executable;                      ///< the `formation` binary to start; default: this one
  bool write_report{true};                     ///< DIR/report.html, as `formation run`
  bool allow_infeasible{false};                ///< run a plan that `formation run` would refuse
  NetworkMode network{NetworkMode::loopback};  ///< unless CYCLONEDDS_URI is set
  std::filesystem::path record;                ///< the run as rosbag2 MCAP, written by the world; empty: none
  std::optional<std::string> run_id;           ///< NodeOptions::run_id of every process; default: new_run_id()
  std::string link;                            ///< NodeOptions::link of every process, as parse_link reads it
  /// Followers per process (1 to kMaxRobotsPerProcess): 1 runs every robot in a process of its own, as
  /// robots on their own computers run; more run them N to a process on one participant, which on one
  /// host spares a process wake-up per robot (docs/dds.md, "Several robots in one process"). The
  /// leader has a process of its own either way.
  std::size_t robots_per_process{1};
};

/// The most followers one process runs: each is a thread and a ROS 2 node of the process's participant.
inline constexpr std::size_t kMaxRobotsPerProcess = 256;

/// The robots of one process `formation launch` starts, by index in the plan, and the process's name
/// (its log is logs/<name>.log): the robot's name when it runs one, else "followers-K", K from 1.
struct ProcessGroup {
  std::string name;
  std::vector<std::size_t> robots;
};

/// The leader alone, then the followers in plan order, `robots_per_process` to a process (the last
/// may have fewer).
[[nodiscard]] std::vector<ProcessGroup> process_groups(const Plan& plan, std::size_t robots_per_process);

/// A new run id: 16 hexadecimal digits from the system's random source, so that two launches on one
/// domain, by one user or two, do not share one.
[[nodiscard]] std::string new_run_id();

/// The Cyclone DDS configuration of `mode` that ships with the project (config/cyclonedds-<mode>.xml):
/// the installed copy, else the source tree's. Empty when neither exists.
[[nodiscard]] std::filesystem::path shipped_dds_config(NetworkMode mode = NetworkMode::loopback);

/// True when this host has an IPv4 interface that is up, running and not a loopback one: Cyclone's
/// choice of default interface is then not lo.
[[nodiscard]] bool has_network_interface();

/// The CYCLONEDDS_URI of `mode`: file://<shipped_dds_config(mode)>, followed, when
/// `network_interface` (has_network_interface()), by an inline part adding the default interface
/// (loopback: with multicast off). Empty when the shipped file is missing.
[[nodiscard]] std::string dds_config_uri(NetworkMode mode, bool network_interface);

/// The CYCLONEDDS_URI a process of the formation uses: the user's when it is set (returned as is),
/// else dds_config_uri(mode, has_network_interface()). `chosen` says which, for the log.
[[nodiscard]] std::string dds_config_in_use(NetworkMode mode, std::string& chosen);

/// The domain of ROS_DOMAIN_ID, or 0 when it is not set. Throws std::runtime_error when it is not a
/// non-negative integer. (Whether it fits the ports: require_domain_fits.)
[[nodiscard]] std::uint32_t default_domain();

/// Cyclone DDS's mapping of a domain and a participant index to UDP ports: the port of a kind is
/// base + domain_gain·domain + offset, plus participant_gain·index for the unicast ones. The
/// defaults are Cyclone DDS's own (Discovery/Ports and Discovery/MaxAutoParticipantIndex).
struct DdsPortMapping {
  std::uint64_t base{7400};
  std::uint64_t domain_gain{250};
  std::uint64_t participant_gain{2};
  std::uint64_t multicast_meta_offset{0};          ///< d0
  std::uint64_t unicast_meta_offset{10};           ///< d1
  std::uint64_t multicast_data_offset{1};          ///< d2
  std::uint64_t unicast_data_offset{11};           ///< d3
  std::uint64_t max_participant_index{9};          ///< the highest index a participant of the domain may take
  std::string source{"the Cyclone DDS defaults"};  ///< where the values come from, for messages

  /// The highest port a participant of `domain` may bind or send to.
  [[nodiscard]] std::uint64_t highest_port(std::uint64_t domain) const;
  /// The largest domain whose highest port is at most 65535; empty when not even domain 0 fits.
  [[nodiscard]] std::optional<std::uint32_t> largest_domain() const;
};

/// The mapping a Cyclone DDS XML configuration sets (Discovery/Ports/* and
/// Discovery/MaxAutoParticipantIndex, outside comments); what it does not set keeps `defaults`.
[[nodiscard]] DdsPortMapping parse_port_mapping(std::string_view xml, const DdsPortMapping& defaults = {});

/// The mapping of a CYCLONEDDS_URI value: each of its comma-separated parts in turn, a file
/// (file://PATH or PATH) that can be read or an inline <CycloneDDS> text; the Cyclone DDS defaults where
/// none says otherwise.
[[nodiscard]] DdsPortMapping port_mapping_of_uri(std::string_view uri);

/// The mapping of the configuration a process uses: CYCLONEDDS_URI when it is set, else the file
/// `fallback` (`formation launch` gives its processes the shipped configuration), else the defaults.
[[nodiscard]] DdsPortMapping port_mapping_in_use(const std::filesystem::path& fallback);

/// Throws std::runtime_error when `domain` needs a port above 65535 with `ports`, naming `source` (the
/// option or variable that chose the domain), the port it would need and the largest domain allowed.
void require_domain_fits(std::uint32_t domain, const DdsPortMapping& ports, std::string_view source);

/// The most processes `formation launch` starts on one host (the world and one per robot), whatever the
/// configuration allows: each is a whole Cyclone DDS participant with its own threads and memory.
inline constexpr std::size_t kMaxLaunchProcesses = 256;

/// Throws std::runtime_error when `processes` participants (the world and one per robot) do not fit
/// `ports`' participant indices (0..MaxAutoParticipantIndex) or kMaxLaunchProcesses, saying how to
/// raise the limit or what to run instead.
void require_processes_fit(std::size_t processes, const DdsPortMapping& ports);

/// The largest formations that fit Debian's iceoryx 2.0.3 (one RouDi per host: 512 publishers, 1024
/// subscribers, 256 events per process's listener) over shared memory. A robot publishes 8 topics (the
/// world's joint_states and uwb/ranges for it, its node's five and ros_discovery_info) and subscribes 7 (4
/// of them the world's readers, which share one listener); with the safety filter each node also reads
/// every other robot's neighbor_state.
inline constexpr std::size_t kIceoryxPublishers = 512;
inline constexpr std::size_t kIceoryxSubscribers = 1024;
inline constexpr std::size_t kIceoryxListenerEvents = 256;

/// Throws std::runtime_error when `robots` robots (with the safety filter on or off) would need more
/// iceoryx publishers, subscribers or listener events than kIceoryx* (the world's listener, and that of a
/// process of `robots_per_process` followers): iceoryx ends a process past them.
void require_shared_memory_fits(std::size_t robots, bool safety, std::size_t robots_per_process = 1);

/// Runs the formation; returns the exit code (0 when every process completed the run).
int launch(const LaunchOptions& options, std::ostream& out);

}  // namespace formation::dds
