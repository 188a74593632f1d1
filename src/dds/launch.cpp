#include "formation/dds/launch.hpp"

#include <poll.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "formation/core/validation.hpp"
#include "formation/dds/messages.hpp"
#include "formation/dds/nodes.hpp"
#include "formation/dds/process.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"

#ifndef FORMATION_DDS_CONFIG_INSTALLED
#define FORMATION_DDS_CONFIG_INSTALLED ""
#endif
#ifndef FORMATION_DDS_CONFIG_SOURCE
#define FORMATION_DDS_CONFIG_SOURCE ""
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

std::filesystem::path shipped_dds_config() {
  for (const char* candidate : {FORMATION_DDS_CONFIG_INSTALLED, FORMATION_DDS_CONFIG_SOURCE}) {
    const std::filesystem::path path(candidate);
    if (!path.empty() && std::filesystem::exists(path)) return path;
  }
  return {};
}

std::uint32_t default_domain() {
  const char* text = std::getenv("ROS_DOMAIN_ID");
  if (text == nullptr || *text == '\0') return 0;
  char* end = nullptr;
  const long value = std::strtol(text, &end, 10);
  if (*end != '\0' || value < 0 || value > 232) {
    throw ParameterError("ROS_DOMAIN_ID", std::string("\"") + text + "\" is not a domain id in [0, 232]");
  }
  return static_cast<std::uint32_t>(value);
}

namespace {

// The environment of every process: the Cyclone DDS configuration, unless the user chose one.
std::vector<std::string> process_environment(std::ostream& out) {
  std::vector<std::string> env{"FORMATION_LAUNCH_PID=" + std::to_string(getpid())};
  const char* user_uri = std::getenv("CYCLONEDDS_URI");
  if (user_uri != nullptr && *user_uri != '\0') {
    out << "launch: Cyclone DDS configuration from CYCLONEDDS_URI=" << user_uri << "\n";
    return env;
  }
  const std::filesystem::path config = shipped_dds_config();
  if (config.empty()) {
    out << "launch: warning: config/cyclonedds-loopback.xml not found; Cyclone DDS defaults apply\n";
  } else {
    env.push_back("CYCLONEDDS_URI=file://" + std::filesystem::absolute(config).string());
    out << "launch: Cyclone DDS configuration " << config.string() << " (loopback only)\n";
  }
  return env;
}

// Starts the world, then one node per robot, each with its own log.
std::vector<Member> start_processes(const LaunchOptions& options, const Plan& plan, std::uint32_t domain,
                                    const std::vector<std::string>& env, std::ostream& out) {
  const std::string executable = options.executable.empty() ? current_executable() : options.executable;
  std::vector<std::string> common{"--domain", std::to_string(domain), "--reply-timeout", number(options.reply_timeout)};
  if (!options.scenario_file.empty()) common.insert(common.begin(), options.scenario_file);
  std::vector<Member> members;
  const auto start = [&](const std::string& name, bool is_world, std::vector<std::string> args) {
    std::vector<std::string> argv{executable, "node"};
    argv.insert(argv.end(), args.begin(), args.end());
    argv.insert(argv.end(), common.begin(), common.end());
    Member member{name, is_world, ChildProcess(argv, {env, true, true}),
                  std::ofstream(options.out_dir / "logs" / (name + ".log")), std::nullopt};
    out << "launch: started " << name << " (pid " << member.process.pid() << ")" << std::endl;
    members.push_back(std::move(member));
  };
  std::vector<std::string> world{"world", "--out", options.out_dir.string(), "--rate", number(options.rate)};
  if (!options.write_report) world.push_back("--no-report");
  if (options.allow_infeasible) world.push_back("--allow-infeasible");
  start(std::string(kWorldProcessName), true, world);
  for (std::size_t i = 0; i < plan.robots.size(); ++i) {
    start(plan.robots[i].name, false, {i == 0 ? "leader" : "follower", "--robot", plan.robots[i].name});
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

int launch(const LaunchOptions& options, std::ostream& out) {
  const Scenario scenario =
      options.scenario_file.empty() ? Scenario{} : io::load_scenario(options.scenario_file);
  const Plan plan = make_plan(scenario);
  require_ros_names(plan);
  require_drivable(plan, options.allow_infeasible);
  const std::uint32_t domain = options.domain.value_or(default_domain());
  const std::vector<std::string> env = process_environment(out);
  std::filesystem::create_directories(options.out_dir / "logs");
  install_stop_handlers();
  out << "launch: " << plan.robots.size() << " robots and the world on DDS domain " << domain << "; logs in "
      << (options.out_dir / "logs").string() << "\n" << std::flush;
  std::vector<Member> members = start_processes(options, plan, domain, env, out);
  return supervise(members, out);
}

}  // namespace formation::dds
