#include "formation/dds/launch.hpp"

#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

#include "formation/core/validation.hpp"
#include "formation/dds/link.hpp"
#include "formation/dds/entities.hpp"
#include "formation/dds/messages.hpp"
#include "formation/dds/nodes.hpp"
#include "formation/dds/process.hpp"
#include "formation/dds/recording.hpp"
#include "formation/io/run_files.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"

// The folders of the shipped configurations: installed (share/formation) and in the source tree.
#ifndef FORMATION_DDS_CONFIG_INSTALLED_DIR
#define FORMATION_DDS_CONFIG_INSTALLED_DIR ""
#endif
#ifndef FORMATION_DDS_CONFIG_SOURCE_DIR
#define FORMATION_DDS_CONFIG_SOURCE_DIR ""
#endif

namespace formation::dds {

namespace {

using Clock = std::chrono::steady_clock;

struct Member {
  std::string name;  ///< the world's process name or the robot's name
  bool is_world{false};
  ChildProcess process;
  std::ofstream log;
  std::optional<ExitStatus> status;
};

std::string number(double value) {
  std::ostringstream out;
  out.precision(12);
  out << value;
  return out.str();
}

}  // namespace

std::string to_string(NetworkMode mode) { return enum_name<NetworkMode>(kNetworkModeNames, mode); }

NetworkMode parse_network_mode(std::string_view text) {
  if (const std::optional<NetworkMode> mode = enum_value<NetworkMode>(kNetworkModeNames, text)) return *mode;
  throw std::invalid_argument("--network " + std::string(text) + ": not a network mode (loopback or host)");
}

std::filesystem::path shipped_dds_config(NetworkMode mode) {
  const std::string name = "cyclonedds-" + to_string(mode) + ".xml";
  for (const char* folder : {FORMATION_DDS_CONFIG_INSTALLED_DIR, FORMATION_DDS_CONFIG_SOURCE_DIR}) {
    if (*folder == '\0') continue;
    const std::filesystem::path path = std::filesystem::path(folder) / name;
    if (std::filesystem::exists(path)) return path;
  }
  return {};
}

bool has_network_interface() {
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return false;
  bool found = false;
  for (const ifaddrs* entry = list; entry != nullptr && !found; entry = entry->ifa_next) {
    const unsigned flags = entry->ifa_flags;
    found = entry->ifa_addr != nullptr && entry->ifa_addr->sa_family == AF_INET && (flags & IFF_UP) != 0 &&
            (flags & IFF_RUNNING) != 0 && (flags & IFF_LOOPBACK) == 0;
  }
  freeifaddrs(list);
  return found;
}

std::string dds_config_uri(NetworkMode mode, bool network_interface) {
  const std::filesystem::path file = shipped_dds_config(mode);
  if (file.empty()) return {};
  std::string uri = "file://" + std::filesystem::absolute(file).string();
  // No comma inside: Cyclone DDS splits CYCLONEDDS_URI at commas.
  if (network_interface) {
    uri += std::string(",<CycloneDDS xmlns=\"https://cdds.io/config\"><Domain Id=\"any\"><General><Interfaces>") +
           (mode == NetworkMode::host ? "<NetworkInterface autodetermine=\"true\" priority=\"default\"/>"
                                      : "<NetworkInterface autodetermine=\"true\" multicast=\"false\"/>") +
           "</Interfaces></General></Domain></CycloneDDS>";
  }
  return uri;
}

std::string dds_config_in_use(NetworkMode mode, std::string& chosen) {
  const char* user_uri = std::getenv("CYCLONEDDS_URI");
  if (user_uri != nullptr && *user_uri != '\0') {
    chosen = "from CYCLONEDDS_URI=" + std::string(user_uri) + " (--network does not apply)";
    return user_uri;
  }
  const bool interface = has_network_interface();
  std::string uri = dds_config_uri(mode, interface);
  if (uri.empty()) {
    chosen = "warning: config/cyclonedds-" + to_string(mode) + ".xml not found; Cyclone DDS defaults apply";
  } else {
    chosen = shipped_dds_config(mode).string() + " (--network " + to_string(mode) +
             (interface ? ", with this host's default interface" : ", lo only: no other interface") + ")";
  }
  return uri;
}

std::uint32_t default_domain() {
  const char* text = std::getenv("ROS_DOMAIN_ID");
  if (text == nullptr || *text == '\0') return 0;
  char* end = nullptr;
  errno = 0;
  const unsigned long long value = std::strtoull(text, &end, 10);
  if (*end != '\0' || *text == '-' || *text == '+' || errno == ERANGE ||
      value > std::numeric_limits<std::uint32_t>::max()) {
    throw std::runtime_error(std::string("ROS_DOMAIN_ID=") + text + ": not a domain id (a non-negative integer)");
  }
  return static_cast<std::uint32_t>(value);
}

std::uint64_t DdsPortMapping::highest_port(std::uint64_t domain) const {
  const std::uint64_t unicast =
      std::max(unicast_meta_offset, unicast_data_offset) + participant_gain * max_participant_index;
  return base + domain_gain * domain + std::max({multicast_meta_offset, multicast_data_offset, unicast});
}

std::optional<std::uint32_t> DdsPortMapping::largest_domain() const {
  constexpr std::uint64_t kLastPort = 65535;
  const std::uint64_t lowest = highest_port(0);
  if (lowest > kLastPort) return std::nullopt;
  const std::uint64_t largest =
      domain_gain == 0 ? std::numeric_limits<std::uint32_t>::max() : (kLastPort - lowest) / domain_gain;
  return static_cast<std::uint32_t>(std::min<std::uint64_t>(largest, std::numeric_limits<std::uint32_t>::max()));
}

namespace {

/// `xml` without its comments.
std::string without_comments(std::string_view xml) {
  std::string text;
  for (std::size_t at = 0; at < xml.size();) {
    const std::size_t open = xml.find("<!--", at);
    text.append(xml.substr(at, open == std::string_view::npos ? std::string_view::npos : open - at));
    if (open == std::string_view::npos) break;
    const std::size_t close = xml.find("-->", open + 4);
    at = close == std::string_view::npos ? xml.size() : close + 3;
  }
  return text;
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

/// The values of every element <tag>N</tag> (or <prefix:tag attributes>N</...>) that holds an integer.
std::vector<std::uint64_t> element_values(const std::string& text, std::string_view tag) {
  std::vector<std::uint64_t> values;
  for (std::size_t at = text.find(tag); at != std::string::npos; at = text.find(tag, at + 1)) {
    std::size_t start = at;  // the name's prefix, if any, back to its '<'
    while (start > 0 && (std::isalnum(static_cast<unsigned char>(text[start - 1])) != 0 || text[start - 1] == ':' ||
                         text[start - 1] == '_' || text[start - 1] == '-' || text[start - 1] == '.')) {
      --start;
    }
    if (start == 0 || text[start - 1] != '<') continue;
    if (start != at && text[at - 1] != ':') continue;  // part of a longer name
    std::size_t end = at + tag.size();
    if (end >= text.size() || (text[end] != '>' && !is_space(text[end]))) continue;
    end = text.find('>', end);
    if (end == std::string::npos || text[end - 1] == '/') continue;
    std::size_t digit = end + 1;
    while (digit < text.size() && is_space(text[digit])) ++digit;
    std::size_t stop = digit;
    while (stop < text.size() && stop - digit < 9 && std::isdigit(static_cast<unsigned char>(text[stop])) != 0) ++stop;
    std::size_t after = stop;
    while (after < text.size() && is_space(text[after])) ++after;
    if (stop == digit || after >= text.size() || text[after] != '<') continue;
    values.push_back(std::stoull(text.substr(digit, stop - digit)));
  }
  return values;
}

}  // namespace

DdsPortMapping parse_port_mapping(std::string_view xml, const DdsPortMapping& defaults) {
  const std::string text = without_comments(xml);
  DdsPortMapping ports = defaults;
  // The largest where an element appears more than once (one per <Domain>): every section must fit.
  const auto read = [&text](std::string_view tag, std::uint64_t& value) {
    const std::vector<std::uint64_t> values = element_values(text, tag);
    if (!values.empty()) value = *std::max_element(values.begin(), values.end());
  };
  read("BasePort", ports.base);
  read("DomainGain", ports.domain_gain);
  read("ParticipantGain", ports.participant_gain);
  read("MulticastMetaOffset", ports.multicast_meta_offset);
  read("UnicastMetaOffset", ports.unicast_meta_offset);
  read("MulticastDataOffset", ports.multicast_data_offset);
  read("UnicastDataOffset", ports.unicast_data_offset);
  read("MaxAutoParticipantIndex", ports.max_participant_index);
  return ports;
}

namespace {

/// The text of a configuration file, or nothing when it is not a readable regular file of at most 1 MiB.
std::optional<std::string> read_config(const std::filesystem::path& file) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(file, error) || std::filesystem::file_size(file, error) > (1U << 20U) ||
      error) {
    return std::nullopt;
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string trimmed(std::string_view text) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return {};
  return std::string(text.substr(first, text.find_last_not_of(" \t\r\n") - first + 1));
}

}  // namespace

DdsPortMapping port_mapping_of_uri(std::string_view uri) {
  DdsPortMapping ports;
  const std::string whole = trimmed(uri);
  if (whole.starts_with("<")) {
    ports = parse_port_mapping(whole, ports);
    ports.source = "the inline configuration of CYCLONEDDS_URI";
    return ports;
  }
  std::vector<std::string> read;
  for (std::size_t start = 0; start <= whole.size();) {
    const std::size_t comma = std::min(whole.find(',', start), whole.size());
    std::string part = trimmed(std::string_view(whole).substr(start, comma - start));
    start = comma + 1;
    if (part.empty()) continue;
    if (part.starts_with("<")) {
      ports = parse_port_mapping(part, ports);
      read.push_back("an inline part of CYCLONEDDS_URI");
      continue;
    }
    if (part.starts_with("file://")) part = part.substr(7);
    if (const auto text = read_config(part)) {
      ports = parse_port_mapping(*text, ports);
      read.push_back(part);
    }
  }
  if (read.empty()) {
    ports.source = "the Cyclone DDS defaults (CYCLONEDDS_URI=" + whole + " could not be read)";
  } else {
    ports.source = "CYCLONEDDS_URI (";
    for (std::size_t i = 0; i < read.size(); ++i) ports.source += (i == 0 ? "" : ", ") + read[i];
    ports.source += ")";
  }
  return ports;
}

DdsPortMapping port_mapping_in_use(const std::filesystem::path& fallback) {
  const char* uri = std::getenv("CYCLONEDDS_URI");
  if (uri != nullptr && *uri != '\0') return port_mapping_of_uri(uri);
  if (!fallback.empty()) {
    if (const auto text = read_config(fallback)) {
      DdsPortMapping ports = parse_port_mapping(*text);
      ports.source = fallback.string();
      return ports;
    }
  }
  return DdsPortMapping{};
}

void require_domain_fits(std::uint32_t domain, const DdsPortMapping& ports, std::string_view source) {
  const std::uint64_t port = ports.highest_port(domain);
  if (port <= 65535) return;
  const std::optional<std::uint32_t> largest = ports.largest_domain();
  const std::uint64_t unicast = std::max(ports.unicast_meta_offset, ports.unicast_data_offset);
  std::ostringstream message;
  message << source << ": domain " << domain << " needs UDP port " << port << " = " << ports.base << " + "
          << ports.domain_gain << "*" << domain << " + ";
  if (ports.highest_port(0) == ports.base + unicast + ports.participant_gain * ports.max_participant_index) {
    message << unicast << " + " << ports.participant_gain << "*" << ports.max_participant_index
            << " (MaxAutoParticipantIndex " << ports.max_participant_index << ", from " << ports.source << ")";
  } else {
    message << ports.highest_port(0) - ports.base << " (from " << ports.source << ")";
  }
  message << ", above 65535; ";
  if (largest) {
    message << "the largest domain that fits is " << *largest;
  } else {
    message << "no domain fits this configuration";
  }
  throw std::runtime_error(message.str());
}

void require_processes_fit(std::size_t processes, const DdsPortMapping& ports) {
  const std::uint64_t indices = ports.max_participant_index + 1;
  if (processes > kMaxLaunchProcesses) {
    throw std::runtime_error("launch: " + std::to_string(processes) + " processes (the world and " +
                             std::to_string(processes - 1) + " for the robots), at most " +
                             std::to_string(kMaxLaunchProcesses) +
                             " run on one host; run several followers per process (--robots-per-process) or simulate "
                             "a formation this large in one process with `formation run`");
  }
  if (processes > indices) {
    throw std::runtime_error(
        "launch: " + std::to_string(processes) + " processes (the world and " + std::to_string(processes - 1) +
        " for the robots) need as many DDS participant indices, and " + ports.source + " allows " +
        std::to_string(indices) + " (MaxAutoParticipantIndex " + std::to_string(ports.max_participant_index) +
        "); raise Discovery/MaxAutoParticipantIndex in a configuration given by CYCLONEDDS_URI, "
        "run several followers per process (--robots-per-process), or use `formation run`");
  }
}

void require_shared_memory_fits(std::size_t robots, bool safety, std::size_t robots_per_process) {
  // The world's /clock and announcement publish once for all robots; its listener also wakes itself. A
  // node process's listener holds each of its robots' encoders, ranges, parent state and neighbours' states.
  const std::size_t publishers = 8 * robots + 2;
  const std::size_t subscribers = 7 * robots + (safety ? robots * (robots - 1) : 0);
  const std::size_t world_events = 4 * robots + 1;
  const std::size_t node_events =
      std::min(robots_per_process, robots > 0 ? robots - 1 : 0) * (3 + (safety ? robots - 1 : 0)) + 1;
  const auto refuse = [&](std::size_t needed, std::size_t limit, const std::string& what) {
    throw std::runtime_error("launch: " + std::to_string(robots) + " robots" + (safety ? " with the safety filter" : "") +
                             " over shared memory (FORMATION_DDS_SHARED_MEMORY=1) need " + std::to_string(needed) +
                             " iceoryx " + what + ", and iceoryx allows " + std::to_string(limit) +
                             "; unset FORMATION_DDS_SHARED_MEMORY to launch them over UDP");
  };
  if (publishers > kIceoryxPublishers) refuse(publishers, kIceoryxPublishers, "publishers");
  if (subscribers > kIceoryxSubscribers) refuse(subscribers, kIceoryxSubscribers, "subscribers");
  if (world_events > kIceoryxListenerEvents) refuse(world_events, kIceoryxListenerEvents, "events in the world's listener");
  if (node_events > kIceoryxListenerEvents) {
    refuse(node_events, kIceoryxListenerEvents,
           "events in the listener of a process of " + std::to_string(robots_per_process) + " followers");
  }
}

namespace {

// The environment of every process: the Cyclone DDS configuration of the network mode, unless the
// user chose one.
std::vector<std::string> process_environment(NetworkMode mode, std::ostream& out) {
  std::vector<std::string> env{"FORMATION_LAUNCH_PID=" + std::to_string(getpid())};
  std::string chosen;
  const std::string uri = dds_config_in_use(mode, chosen);
  out << "launch: Cyclone DDS configuration " << chosen << "\n";
  if (!uri.empty()) env.push_back("CYCLONEDDS_URI=" + uri);
  return env;
}

// Starts the world, then the robots' processes (process_groups), each with its own log.
std::vector<Member> start_processes(const LaunchOptions& options, const Plan& plan, std::uint32_t domain,
                                    const std::string& run_id, const std::vector<std::string>& env,
                                    const std::filesystem::path& stage, const io::StagedFile* record_file,
                                    std::ostream& out) {
  const std::string executable = options.executable.empty() ? current_executable() : options.executable;
  std::vector<std::string> common{
      "--domain", std::to_string(domain), "--reply-timeout", number(options.reply_timeout), "--run-id", run_id,
      "--rate",   number(options.rate)};
  if (const LinkParams link = parse_link(options.link); link.enabled()) {
    common.push_back("--link");
    common.push_back(to_string(link));
  }
  if (!options.scenario_file.empty()) common.insert(common.begin(), options.scenario_file);
  std::vector<Member> members;
  const auto start = [&](const std::string& name, bool is_world, std::vector<std::string> args) {
    std::vector<std::string> argv{executable, "node"};
    argv.insert(argv.end(), args.begin(), args.end());
    argv.insert(argv.end(), common.begin(), common.end());
    Member member{name, is_world, ChildProcess(argv, {env, true, true}),
                  std::ofstream(stage / "logs" / (name + ".log")), std::nullopt};
    out << "launch: started " << name << " (pid " << member.process.pid() << ")" << std::endl;
    members.push_back(std::move(member));
  };
  // The world writes its files into the launch's stage, which the launch puts in place once every
  // process has completed.
  std::vector<std::string> world{"world", "--out", stage.string()};
  if (!options.write_report) world.push_back("--no-report");
  if (options.allow_infeasible) world.push_back("--allow-infeasible");
  if (record_file != nullptr) {
    world.push_back("--record");
    world.push_back(record_file->path().string());
  }
  start(std::string(kWorldProcessName), true, world);
  for (const ProcessGroup& group : process_groups(plan, options.robots_per_process)) {
    std::string robots;
    for (const std::size_t i : group.robots) robots += (robots.empty() ? "" : ",") + plan.robots[i].name;
    start(group.name, false, {group.robots.front() == 0 ? "leader" : "follower", "--robot", robots});
  }
  return members;
}

// Every process's output into its log and, prefixed with its name, onto `out`; the world's progress
// lines overwrite each other on a terminal.
class OutputMux {
 public:
  explicit OutputMux(std::ostream& out) : out_(out), terminal_(isatty(STDOUT_FILENO) != 0) {}

  void drain(Member& member) {
    for (const std::string& line : member.process.read_output()) print(member, line);
  }

  /// `out`, after ending a progress line in the way.
  std::ostream& message() {
    if (progress_shown_) out_ << "\n";
    progress_shown_ = false;
    return out_;
  }

 private:
  void print(Member& member, const std::string& line) {
    member.log << line << "\n";
    member.log.flush();
    if (terminal_ && line.find("world: progress:") != std::string::npos) {
      out_ << "\r[" << member.name << "] " << line.substr(line.find("progress:")) << "   " << std::flush;
      progress_shown_ = true;
      return;
    }
    message() << "[" << member.name << "] " << line << std::endl;
  }

  std::ostream& out_;
  bool terminal_;
  bool progress_shown_{false};
};

// Waits for every process: stops them all on Ctrl-C or when one fails, and any that outlive the world
// by 10 s; kills what has not stopped 5 s after being told to. Returns the launch's exit code.
int supervise(std::vector<Member>& members, std::ostream& out) {
  OutputMux mux(out);
  enum class Phase { running, finishing, stopping } phase = Phase::running;
  Clock::time_point phase_start = Clock::now();
  const auto enter = [&](Phase next, int signal) {
    for (Member& member : members) member.process.send(signal);
    phase = next;
    phase_start = Clock::now();
  };
  int result = kExitOk;
  for (;;) {
    std::vector<pollfd> fds;
    for (Member& member : members) {
      if (member.process.output_fd() >= 0) fds.push_back({member.process.output_fd(), POLLIN, 0});
    }
    if (!fds.empty()) static_cast<void>(::poll(fds.data(), fds.size(), 100));
    for (Member& member : members) mux.drain(member);

    if (stop_requested() && phase != Phase::stopping) {
      mux.message() << "launch: interrupted: stopping every process" << std::endl;
      enter(Phase::stopping, SIGTERM);
      result = kExitStopped;
    }
    bool all_done = true;
    for (Member& member : members) {
      if (!member.status) member.status = member.process.poll();
      if (!member.status) {
        all_done = false;
        continue;
      }
      if (phase == Phase::running && !member.status->success()) {
        mux.message() << "launch: " << member.name << " (pid " << member.process.pid() << ") "
                      << member.status->describe() << " before the end of the run: stopping every process" << std::endl;
        enter(Phase::stopping, SIGTERM);
        result = kExitFailed;
      } else if (phase == Phase::running && member.is_world) {
        phase = Phase::finishing;  // the run is recorded: the nodes end on their own after the last step
        phase_start = Clock::now();
      }
    }
    if (all_done) break;
    const double in_phase = std::chrono::duration<double>(Clock::now() - phase_start).count();
    if (phase == Phase::finishing && in_phase > 10.0) {
      out << "launch: nodes still running 10 s after the world finished: stopping them\n";
      enter(Phase::stopping, SIGTERM);
    } else if (phase == Phase::stopping && in_phase > 5.0) {
      for (Member& member : members) member.process.send(SIGKILL);
    }
  }
  for (Member& member : members) mux.drain(member);
  std::ostream& summary = mux.message();
  for (Member& member : members) {
    if (result == kExitOk && !member.status->success()) result = kExitFailed;
    summary << "launch: " << member.name << " " << member.status->describe() << "\n";
  }
  summary << std::flush;
  return result;
}

}  // namespace

std::string new_run_id() {
  std::random_device source;
  const std::uint64_t value = (static_cast<std::uint64_t>(source()) << 32) ^ source();
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(value));
  return text;
}

std::vector<ProcessGroup> process_groups(const Plan& plan, std::size_t robots_per_process) {
  std::vector<ProcessGroup> groups;
  if (plan.robots.empty()) return groups;
  groups.push_back({plan.robots.front().name, {0}});
  const std::size_t per = std::max<std::size_t>(1, robots_per_process);
  for (std::size_t i = 1; i < plan.robots.size(); i += per) {
    ProcessGroup group;
    for (std::size_t j = i; j < std::min(i + per, plan.robots.size()); ++j) group.robots.push_back(j);
    group.name = per == 1 ? plan.robots[i].name : "followers-" + std::to_string(groups.size());
    groups.push_back(std::move(group));
  }
  return groups;
}

int launch(const LaunchOptions& options, std::ostream& out) {
  if (options.run_id) require_valid_run_id(*options.run_id, "--run-id");
  // Before any computing: the output folder and the domain's ports.
  io::check_output_dir(options.out_dir, options.scenario_file);
  if (!options.record.empty()) io::check_record_file(options.record, options.out_dir, options.scenario_file);
  const std::uint32_t domain = options.domain.value_or(default_domain());
  const char* ros_domain = std::getenv("ROS_DOMAIN_ID");
  const DdsPortMapping ports = port_mapping_in_use(shipped_dds_config(options.network));
  require_domain_fits(domain, ports,
                      options.domain                                 ? "--domain " + std::to_string(domain)
                      : ros_domain != nullptr && *ros_domain != '\0' ? "ROS_DOMAIN_ID=" + std::string(ros_domain)
                                                                     : std::string("the default domain 0"));
  const io::ScenarioFile file =
      options.scenario_file.empty() ? io::ScenarioFile{} : io::load_scenario_file(options.scenario_file);
  const Scenario& scenario = file.scenario;
  require_node_faults(scenario);
  // Before planning: the robots of the formation, and so the processes, are known from the scenario.
  if (options.robots_per_process < 1 || options.robots_per_process > kMaxRobotsPerProcess) {
    throw std::invalid_argument("--robots-per-process " + std::to_string(options.robots_per_process) +
                                ": must be 1 to " + std::to_string(kMaxRobotsPerProcess));
  }
  if (options.robots_per_process > 1 && parse_link(options.link).enabled()) {
    throw std::invalid_argument(
        "--link emulates the link of a process of one robot: it needs --robots-per-process 1, not " +
        std::to_string(options.robots_per_process));
  }
  const std::size_t followers = formation_followers(scenario.formation).size();
  require_processes_fit(2 + (followers + options.robots_per_process - 1) / options.robots_per_process, ports);
  if (shared_memory_requested()) {
    require_shared_memory_fits(followers + 1, scenario.safety.enabled, options.robots_per_process);
  }
  io::check_before_planning(file, kDefaultMaxSamples, true);
  if (!options.record.empty()) Recorder::require_within_budget(scenario);
  const Plan plan = plan_scenario(scenario);
  require_ros_names(plan);
  require_drivable(plan, options.allow_infeasible);
  if (!options.record.empty()) Recorder::require_within_budget(scenario, plan);
  const std::vector<std::string> env = process_environment(options.network, out);
  // Every file of the run (the world's, dds.json, the logs) goes into a stage next to DIR, which
  // replaces DIR whole only when every process has completed: DIR holds one complete run or is left
  // as it was. (Every line of the logs is also shown on `out`.)
  io::OutputStage stage(options.out_dir);
  std::filesystem::create_directories(stage.path() / "logs");
  install_stop_handlers();
  const std::string run_id = options.run_id.value_or(new_run_id());
  out << "launch: " << plan.robots.size() << " robots and the world on DDS domain " << domain << ", run "
      << (run_id.empty() ? std::string("\"\" (the id of processes started by hand)") : run_id) << "; logs in "
      << (options.out_dir / "logs").string() << " when the run completes\n"
      << std::flush;
  // The world records under a temporary name, put in place with the output folder.
  std::optional<io::StagedFile> record_file;
  if (!options.record.empty()) record_file.emplace(options.record);
  std::vector<Member> members =
      start_processes(options, plan, domain, run_id, env, stage.path(), record_file ? &*record_file : nullptr, out);
  const int result = supervise(members, out);
  members.clear();  // closes the logs
  if (result != kExitOk) {
    out << "launch: no files written; " << options.out_dir.string() << " is left as it was\n" << std::flush;
    return result;
  }
  stage.commit();
  if (record_file) record_file->commit();
  out << "launch: wrote " << options.out_dir.string() << "\n" << std::flush;
  return result;
}

}  // namespace formation::dds
