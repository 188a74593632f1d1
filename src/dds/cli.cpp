#include "formation/dds/cli.hpp"

#include <sys/prctl.h>
#include <unistd.h>

#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "formation/core/validation.hpp"
#include "formation/dds/entities.hpp"
#include "formation/dds/launch.hpp"
#include "formation/dds/link.hpp"
#include "formation/dds/nodes.hpp"
#include "formation/io/command_line.hpp"
#include "formation/io/run_files.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"

namespace formation::dds {

namespace {

// A domain's ports must fit below 65535 with the Cyclone DDS configuration in use (require_domain_fits):
// 231 with config/cyclonedds-loopback.xml, 232 with Cyclone DDS's defaults.
constexpr const char* kDomainHelp =
    "DDS domain id (default: ROS_DOMAIN_ID, else 0); at most 231 with config/cyclonedds-loopback.xml";
// The waits and the pace a user may ask for: an hour is longer than any discovery or step should take,
// and a million simulated seconds per wall second is past any run's own speed.
constexpr double kMaxTimeout = 3600.0;  // s
constexpr double kMaxRate = 1e6;
constexpr const char* kLinkHelp =
    "Emulated loss and latency on every process's readers, for tests (docs/dds.md, \"Lossy links\"):\n"
    "key=value,... of loss, p_good_bad, p_bad_good, loss_good, loss_bad (Gilbert-Elliott bursts),\n"
    "latency, jitter (s) and seed; e.g. loss=0.3 or latency=0.1,jitter=0.02 (default: off)";
const CLI::Range kDomainRange(std::int64_t{0}, std::int64_t{std::numeric_limits<std::uint32_t>::max()});

/// Under `formation launch`, a node ends with its launcher (SIGTERM when the launcher dies).
void follow_launcher() {
  const char* launcher = std::getenv("FORMATION_LAUNCH_PID");
  if (launcher == nullptr) return;
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (std::to_string(getppid()) != launcher) request_stop();  // the launcher died before prctl
}

class DdsCommands final : public Commands {
 public:
  explicit DdsCommands(CLI::App& app) {
    node_ = app.add_subcommand(
        "node",
        "Run one process of the distributed formation over DDS (ROS 2 topics and types):\n"
        "  world     simulates every robot's body, motors, encoders and UWB ranges, publishes them,\n"
        "            applies the commands it receives and writes the run's files (--out);\n"
        "  leader    the formation leader's software: plans, estimates its pose, tracks the plan and\n"
        "            publishes its state;\n"
        "  follower  a follower's software: its reference from its leader's state, tracking, failsafe.\n"
        "Every process takes the same scenario. See docs/dds.md for the topics.");
    node_->add_option("role", role_, "world, leader or follower")
        ->required()
        ->check(CLI::IsMember({"world", "leader", "follower"}));
    node_->add_option("scenario", scenario_file_, "Scenario YAML file (default: the built-in default scenario)");
    node_
        ->add_option("-r,--robot", robots_,
                     "The robot this node runs (leader: default the formation's leader); a follower process may\n"
                     "run several, one participant for all (--robot a --robot b or --robot a,b)")
        ->delimiter(',')
        ->allow_extra_args(false);
    add_common(node_);
    node_->add_option("-o,--out", out_dir_, "world: output directory for the run's files (default: none)");
    node_->add_option("--rate", rate_,
                      "Simulated seconds per wall second (0: lock step, as fast as the nodes answer; above 0 the\n"
                      "processes follow the clock and never wait for a late message)")
        ->check(io::finite_number(0.0, kMaxRate))
        ->capture_default_str();
    node_->add_option("--start-timeout", start_timeout_, "world: s to wait for every node before starting")
        ->check(io::finite_positive(kMaxTimeout, "s"))
        ->capture_default_str();
    node_->add_flag("--no-report", no_report_, "world: do not write DIR/report.html");
    add_network(node_, network_);
    node_->add_flag("--allow-infeasible", options_.allow_infeasible,
                    "world: run a plan that breaks a wheel limit or the minimum separation");
    node_->add_option("--record", options_.record, "world: record every topic as rosbag2 MCAP into FILE.mcap");

    launch_ = app.add_subcommand(
        "launch",
        "Run the whole formation on this machine: the world and one process per robot, over Cyclone DDS\n"
        "(--network: seen on this host only, or by the network; CYCLONEDDS_URI, when set, wins).\n"
        "Shows their progress, writes the files of `formation run` plus DIR/dds.json and DIR/logs/,\n"
        "and stops every process on completion, on Ctrl-C, or when any of them dies.");
    launch_->add_option("scenario", launch_options_.scenario_file,
                        "Scenario YAML file (default: the built-in default scenario)");
    launch_
        ->add_option("-o,--out", launch_options_.out_dir,
                     "Output directory: a new or empty folder, or an earlier output, which is replaced whole")
        ->capture_default_str();
    launch_->add_option("--domain", launch_domain_, kDomainHelp)->check(kDomainRange);
    launch_->add_option("--rate", launch_options_.rate,
                        "Simulated seconds per wall second (0: lock step, as fast as possible; above 0 real time:\n"
                        "nothing waits for a late message)")
        ->check(io::finite_number(0.0, kMaxRate))
        ->capture_default_str();
    launch_
        ->add_option("--reply-timeout", launch_options_.reply_timeout,
                     "s a process waits for a message of the current step, per level of the leader chain")
        ->check(io::finite_positive(kMaxTimeout, "s"))
        ->capture_default_str();
    launch_->add_flag("--no-report", launch_no_report_, "Do not write DIR/report.html");
    add_network(launch_, launch_network_);
    launch_->add_flag("--allow-infeasible", launch_options_.allow_infeasible,
                      "Run a plan that breaks a wheel limit or the minimum separation");
    launch_->add_option("--record", launch_options_.record,
                        "Record every topic as rosbag2 MCAP into FILE.mcap (ros2 bag play, Foxglove)");
    launch_->add_option("--link", launch_options_.link, kLinkHelp);
    launch_
        ->add_option("--robots-per-process", launch_options_.robots_per_process,
                     "Followers per process, on one DDS participant (1: a process per robot, as on robots of\n"
                     "their own; more spares a simulation on one host a process wake-up per robot)")
        ->check(CLI::Range(std::size_t{1}, kMaxRobotsPerProcess))
        ->capture_default_str();
    launch_->add_option("--run-id", launch_run_id_,
                        "The run's id, which every process carries and listens for (default: a new random one, so "
                        "that two launches on one domain do not hear each other)");
  }

  [[nodiscard]] bool parsed() const override { return node_->parsed() || launch_->parsed(); }

  int run() override {
    try {
      if (launch_->parsed()) {
        if (launch_domain_ >= 0) launch_options_.domain = static_cast<std::uint32_t>(launch_domain_);
        if (launch_->count("--run-id") > 0) launch_options_.run_id = launch_run_id_;
        launch_options_.write_report = !launch_no_report_;
        launch_options_.network = parse_network_mode(launch_network_);
        static_cast<void>(checked_link(launch_options_.link));  // refused before anything starts
        return launch(launch_options_, std::cout);
      }
      return run_node();
    } catch (const io::ScenarioError& error) {
      std::cerr << "error: " << error.what() << "\n";
    } catch (const ParameterError& error) {
      const std::string& file = launch_->parsed() ? launch_options_.scenario_file : scenario_file_;
      std::cerr << "error: " << (file.empty() ? std::string("default scenario") : file) << ": " << error.what() << "\n";
    } catch (const std::exception& error) {
      std::cerr << "error: " << error.what() << "\n";
    }
    return kExitFailed;
  }

 private:
  void add_common(CLI::App* command) {
    command->add_option("--domain", domain_, kDomainHelp)->check(kDomainRange);
    command
        ->add_option("--reply-timeout", options_.reply_timeout,
                     "s to wait for a message of the current step, per level of the leader chain")
        ->check(io::finite_positive(kMaxTimeout, "s"))
        ->capture_default_str();
    command->add_option("--link", link_, kLinkHelp);
    command->add_option("--run-id", options_.run_id,
                        "The run this process belongs to: it hears only processes of the same run (and ROS 2 nodes); "
                        "launch passes its own (default: the empty id of processes started by hand)");
  }

  /// The option's refusal names the option, not the scenario file (ParameterError would be given its name).
  static LinkParams checked_link(const std::string& spec) {
    try {
      return parse_link(spec);
    } catch (const ParameterError& error) {
      throw std::invalid_argument(error.what());
    }
  }

  static void add_network(CLI::App* command, std::string& mode) {
    command
        ->add_option("--network", mode,
                     "loopback: DDS discovery on this host only, nothing sent to another host; host: also\n"
                     "multicast discovery on the default interface, for ROS 2 nodes here and on other hosts\n"
                     "(docs/dds.md, \"Networks\"). Not applied when CYCLONEDDS_URI is set")
        ->check(CLI::IsMember({"loopback", "host"}))
        ->capture_default_str();
  }

  int run_node() {
    require_valid_run_id(options_.run_id, "--run-id");
    options_.link = checked_link(link_);
    install_stop_handlers();
    follow_launcher();
    // The Cyclone DDS configuration, for this process's participant (Cyclone reads CYCLONEDDS_URI when
    // it creates the domain): the user's or the launcher's CYCLONEDDS_URI, else --network's.
    std::string chosen;
    const std::string uri = dds_config_in_use(parse_network_mode(network_), chosen);
    if (!uri.empty()) setenv("CYCLONEDDS_URI", uri.c_str(), 1);
    // Before any computing: the output folder and the domain's ports (with that configuration).
    if (!out_dir_.empty()) io::check_output_dir(out_dir_, scenario_file_);
    if (!options_.record.empty()) io::check_record_file(options_.record, out_dir_, scenario_file_);
    options_.domain = domain_ >= 0 ? static_cast<std::uint32_t>(domain_) : default_domain();
    const char* ros_domain = std::getenv("ROS_DOMAIN_ID");
    require_domain_fits(options_.domain, port_mapping_in_use({}),
                        domain_ >= 0                                   ? "--domain " + std::to_string(domain_)
                        : ros_domain != nullptr && *ros_domain != '\0' ? "ROS_DOMAIN_ID=" + std::string(ros_domain)
                                                                       : std::string("the default domain 0"));
    const io::ScenarioFile file = scenario_file_.empty() ? io::ScenarioFile{} : io::load_scenario_file(scenario_file_);
    const Scenario& scenario = file.scenario;
    require_node_faults(scenario);
    const Plan plan = plan_scenario(scenario);
    options_.rate = rate_;
    options_.start_timeout = start_timeout_;
    options_.out_dir = out_dir_;
    options_.write_report = !no_report_;
    options_.title =
        "formation launch — " + (scenario_file_.empty() ? std::string("default scenario")
                                                        : std::filesystem::path(scenario_file_).filename().string());
    const Role role = *parse_role(role_);
    if (role == Role::world) return run_world(file, plan, options_, std::cout);
    const std::vector<std::string> robots =
        robots_.empty() && role == Role::leader ? std::vector<std::string>{plan.robots.front().name} : robots_;
    return run_robots(scenario, plan, robots, role, options_, std::cout);
  }

  CLI::App* node_{nullptr};
  CLI::App* launch_{nullptr};
  std::string role_;
  std::string scenario_file_;
  std::vector<std::string> robots_;
  std::filesystem::path out_dir_;
  std::int64_t domain_{-1};
  double rate_{0.0};
  double start_timeout_{60.0};
  NodeOptions options_;
  LaunchOptions launch_options_;
  std::int64_t launch_domain_{-1};
  std::string launch_run_id_;
  std::string link_;
  std::string network_{"loopback"};
  std::string launch_network_{"loopback"};
  bool no_report_{false};
  bool launch_no_report_{false};
};

}  // namespace

std::unique_ptr<Commands> add_commands(CLI::App& app) { return std::make_unique<DdsCommands>(app); }

}  // namespace formation::dds
