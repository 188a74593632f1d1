// The formation as separate processes over Cyclone DDS on loopback (docs/dds.md, "Tests"):
//   - the default scenario as four processes reaches the goal with formation errors within twice
//     those of `formation run`;
//   - killing the leader's process mid-run makes both followers stop within the failsafe bound and
//     nothing moves afterwards; a restarted leader resumes and the followers rejoin;
//   - a push that would collide does not: the nodes' safety filters hear each other, with the same
//     safety figures as `formation run`;
//   - a flood of malformed messages is dropped and counted;
//   - `formation launch` stops every process when one dies, and on SIGINT;
//   - every process announces its ROS 2 node on ros_discovery_info with the GIDs of its endpoints,
//     and every endpoint carries its type hash in USER_DATA, as rmw_cyclonedds does.
// Every case runs on a DDS domain of its own and ends every process it starts (ChildProcess kills
// and reaps its child when it goes out of scope, whatever the outcome).

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iostream>
#include <iterator>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "formation/control/frame_broadcast.hpp"
#include "formation/dds/entities.hpp"
#include "formation/dds/launch.hpp"
#include "formation/dds/message_definitions.hpp"
#include "formation/dds/messages.hpp"
#include "formation/dds/process.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/scenario.hpp"
#include "process_group.hpp"
#include "robots_csv.hpp"
#include "scratch.hpp"

namespace formation::dds {
namespace {

using Clock = std::chrono::steady_clock;

const std::string kFormation = FORMATION_EXECUTABLE;
const std::string kShortScenario = std::string(FORMATION_DDS_TEST_DIR) + "/scenarios/short.yaml";

/// A domain per test case and process, so that concurrent runs do not hear each other.
std::uint32_t test_domain(int salt) { return 1 + static_cast<std::uint32_t>((getpid() * 7 + salt) % 200); }

using formation::dds::test::ProcessGroup;
using formation::dds::test::Scratch;

nlohmann::json read_json(const std::filesystem::path& file) {
  std::ifstream in(file);
  EXPECT_TRUE(in.good()) << file;
  return nlohmann::json::parse(in);
}

/// robots.csv as columns by name, rows of each robot in time order.
struct Trace {
  std::map<std::string, std::vector<std::map<std::string, std::string>>> rows;

  static Trace read(const std::filesystem::path& file) { return {test::read_robots_csv(file)}; }
  [[nodiscard]] const std::vector<std::map<std::string, std::string>>& of(const std::string& robot) const {
    return rows.at(robot);
  }
};

double num(const std::map<std::string, std::string>& row, const std::string& column) {
  return std::stod(row.at(column));
}

/// The largest distance between `robot`'s positions in two traces, row by row (`trace` no longer than `reference`).
double worst_deviation(const Trace& trace, const Trace& reference, const std::string& robot) {
  double worst = 0.0;
  for (std::size_t k = 0; k < trace.of(robot).size(); ++k) {
    const auto& a = trace.of(robot)[k];
    const auto& b = reference.of(robot)[k];
    worst = std::max(worst, std::hypot(num(a, "x") - num(b, "x"), num(a, "y") - num(b, "y")));
  }
  return worst;
}

/// Every step's estimate and pose of `robots` in DIR/launch's robots.csv as in DIR/run's, within 1e-6 m (the
/// messages' conversions differ in the last digits: measured 1e-9 m).
void expect_every_step_as_the_run(const std::filesystem::path& dir, std::initializer_list<const char*> robots) {
  const Trace a = Trace::read(dir / "run" / "robots.csv");
  const Trace b = Trace::read(dir / "launch" / "robots.csv");
  for (const char* robot : robots) {
    ASSERT_EQ(a.of(robot).size(), b.of(robot).size()) << robot;
    double worst = 0.0;
    for (std::size_t k = 0; k < a.of(robot).size(); ++k) {
      for (const char* column : {"x_est", "y_est", "x", "y"}) {
        worst = std::max(worst, std::abs(num(a.of(robot)[k], column) - num(b.of(robot)[k], column)));
      }
    }
    EXPECT_LT(worst, 1e-6) << robot;
  }
}

/// Processes of one test: started with output captured, ended (SIGTERM, then SIGKILL) at the end.
class Processes : public ProcessGroup {
 public:
  explicit Processes(std::uint32_t domain)
      : domain_(domain), env_{"CYCLONEDDS_URI=file://" + shipped_dds_config().string()} {}

  /// `formation node <role> ...` on this test's domain.
  ChildProcess& node(const std::string& name, std::vector<std::string> args) {
    args.insert(args.begin(), {kFormation, "node"});
    args.insert(args.end(), {"--domain", std::to_string(domain_)});
    return start(name, args);
  }
  ChildProcess& start(const std::string& name, const std::vector<std::string>& argv) {
    return ProcessGroup::start(name, argv, env_);
  }

  [[nodiscard]] std::uint32_t domain() const { return domain_; }

 private:
  std::uint32_t domain_;
  std::vector<std::string> env_;
};

/// Listens to rt/clock like a ROS 2 node with use_sim_time.
class SimClock {
 public:
  explicit SimClock(std::uint32_t domain)
      : participant_(domain),
        reader_(participant_, std::string(kClockTopic), QosProfile::ros_clock),
        waitset_(participant_) {
    waitset_.attach(reader_.condition());
  }
  /// Waits until the simulation time reaches `t`, up to `seconds` of wall time; pumps `processes`.
  bool wait_until(double t, double seconds, Processes& processes) {
    const Clock::time_point start = Clock::now();
    while (std::chrono::duration<double>(Clock::now() - start).count() < seconds) {
      reader_.take_each([this](const ClockMsg& msg) { now_ = std::max(now_, from_ros_time(msg.clock).value_or(0.0)); });
      if (now_ >= t) return true;
      processes.pump();
      static_cast<void>(waitset_.wait(0.05));
    }
    return false;
  }
  [[nodiscard]] double now() const { return now_; }
  Participant& participant() { return participant_; }

 private:
  Participant participant_;
  Reader<ClockMsg> reader_;
  WaitSet waitset_;
  double now_{-1.0};
};

/// The events the world recorded for `robot` in dds.json.
std::vector<double> event_times(const nlohmann::json& dds, const std::string& robot, const std::string& event) {
  std::vector<double> times;
  for (const auto& entry : dds.at("events")) {
    if (entry.at("robot") == robot && entry.at("event") == event) times.push_back(entry.at("t").get<double>());
  }
  return times;
}

nlohmann::json robot_entry(const nlohmann::json& dds, const std::string& robot) {
  for (const auto& entry : dds.at("robots")) {
    if (entry.at("name") == robot) return entry;
  }
  ADD_FAILURE() << "no robot " << robot << " in dds.json";
  return {};
}

/// `formation run` and `formation launch` of `scenario` (the default one when empty) side by side, into dir/run
/// and dir/launch; both must succeed. Launch writes its report when `launch_report`.
void run_and_launch(Processes& processes, const std::filesystem::path& dir, const std::string& scenario,
                    bool launch_report = false) {
  std::vector<std::string> run{kFormation, "run"};
  std::vector<std::string> launch{kFormation, "launch"};
  if (!scenario.empty()) {
    run.push_back(scenario);
    launch.push_back(scenario);
  }
  run.insert(run.end(), {"--out", (dir / "run").string(), "--no-report"});
  launch.insert(launch.end(), {"--out", (dir / "launch").string(), "--domain", std::to_string(processes.domain())});
  if (!launch_report) launch.push_back("--no-report");
  processes.start("run", run);
  processes.start("launch", launch);
  const auto ran = processes.wait("run", 600.0);
  ASSERT_TRUE(ran && ran->success()) << processes.output("run");
  const auto launched = processes.wait("launch", 900.0);
  ASSERT_TRUE(launched.has_value()) << "launch did not finish";
  ASSERT_TRUE(launched->success()) << launched->describe();
}

/// dds/tests/scenarios/short.yaml cut to its first `seconds` of simulated time (its own 75 s if none), with
/// `extra` (YAML keys) after it, written to dir/name; returns its path.
std::string short_scenario_with(const std::filesystem::path& dir, const std::string& name, const std::string& extra,
                                std::optional<double> seconds = std::nullopt) {
  std::ifstream in(kShortScenario);
  std::stringstream text;
  text << in.rdbuf();
  std::string yaml = text.str();
  if (seconds) {
    const std::string key = "duration: 75.0";
    const std::size_t at = yaml.find(key);
    EXPECT_NE(at, std::string::npos) << "short.yaml has no " << key;
    if (at != std::string::npos) yaml.replace(at, key.size(), "duration: " + std::to_string(*seconds));
  }
  const std::filesystem::path file = dir / name;
  std::ofstream(file) << yaml << extra;
  return file.string();
}

/// The launch's formation RMS is the run's (printed, with `what` the case), to the messages' conversions.
void expect_formation_rms_as_run(const std::filesystem::path& dir, const std::string& what) {
  const double single = read_json(dir / "run" / "summary.json").at("formation_rms_error_m").get<double>();
  const double distributed = read_json(dir / "launch" / "summary.json").at("formation_rms_error_m").get<double>();
  std::cout << what << ", formation distance error RMS: formation run " << single << " m, the processes "
            << distributed << " m\n";
  EXPECT_NEAR(distributed, single, 1e-6);
}

/// The default scenario as four processes (`formation launch`) against `formation run`.
TEST(DdsRuntime, DefaultScenarioAsFourProcessesMatchesTheSimulator) {
  const Scratch dir_scratch("default");
  const std::filesystem::path& dir = dir_scratch.path();
  Processes processes(test_domain(1));
  ASSERT_NO_FATAL_FAILURE(run_and_launch(processes, dir, "", true));
  for (const char* file : {"plan.json", "plan.csv", "robots.csv", "summary.json", "report.html", "dds.json"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "launch" / file)) << file;
  }

  const nlohmann::json single = read_json(dir / "run" / "summary.json");
  const nlohmann::json distributed = read_json(dir / "launch" / "summary.json");
  const double single_rms = single.at("formation_rms_error_m").get<double>();
  const double distributed_rms = distributed.at("formation_rms_error_m").get<double>();
  std::cout << "formation distance error RMS: formation run " << single_rms << " m, four processes " << distributed_rms
            << " m\n";
  EXPECT_LE(distributed_rms, 2.0 * single_rms);
  ASSERT_EQ(single.at("pairs").size(), distributed.at("pairs").size());
  for (std::size_t i = 0; i < single.at("pairs").size(); ++i) {
    const auto& a = single.at("pairs")[i];
    const auto& b = distributed.at("pairs")[i];
    EXPECT_LE(b.at("rms_error_m").get<double>(), 2.0 * a.at("rms_error_m").get<double>()) << b.dump();
    EXPECT_LE(b.at("max_error_m").get<double>(), 2.0 * a.at("max_error_m").get<double>()) << b.dump();
  }

  // Every robot ends at its plan's final pose (the leader at the scenario's goal), at rest: a follower there
  // keeps correcting its noisy estimate, so its speed over the last 10 s is 0.01-0.02 m/s RMS (seeds 1-6),
  // and one sample of it may be beyond 0.02 m/s; the RMS is held to 0.03 m/s.
  const Plan plan = plan_scenario(Scenario{});
  const Trace trace = Trace::read(dir / "launch" / "robots.csv");
  for (std::size_t r = 0; r < plan.robots.size(); ++r) {
    const RobotPlan& robot = plan.robots[r];
    const auto& rows = trace.of(robot.name);
    const auto& last = rows.back();
    const ReferenceState goal = reference_at(plan, r, plan.leader.duration());
    EXPECT_LT(std::hypot(num(last, "x") - goal.x, num(last, "y") - goal.y), 0.3) << robot.name;
    double squares = 0.0;
    int samples = 0;
    for (const auto& row : rows) {
      if (num(row, "t") < num(last, "t") - 10.0) continue;
      squares += num(row, "v") * num(row, "v");
      ++samples;
    }
    ASSERT_GT(samples, 0) << robot.name;
    EXPECT_LT(std::sqrt(squares / samples), 0.03) << robot.name;
  }
  const nlohmann::json dds = read_json(dir / "launch" / "dds.json");
  for (const RobotPlan& robot : plan.robots) {
    EXPECT_EQ(robot_entry(dds, robot.name).at("missed_steps"), 0) << robot.name;
  }
}

/// A pursuit law (control.law) runs in the robot nodes as in the simulator; the nodes do not send their
/// look-ahead points, so launch's robots.csv has no look-ahead columns where run's has them.
TEST(DdsRuntime, APursuitLawRunsInTheNodesAsInTheSimulator) {
  const Scratch dir_scratch("pursuit");
  const std::filesystem::path& dir = dir_scratch.path();
  const std::string scenario = short_scenario_with(dir, "pursuit.yaml", "control:\n  law: regulated_pure_pursuit\n");
  Processes processes(test_domain(10));
  ASSERT_NO_FATAL_FAILURE(run_and_launch(processes, dir, scenario));
  const double single = read_json(dir / "run" / "summary.json").at("formation_rms_error_m").get<double>();
  const double distributed = read_json(dir / "launch" / "summary.json").at("formation_rms_error_m").get<double>();
  std::cout << "regulated pure pursuit, formation distance error RMS: formation run " << single << " m, four processes "
            << distributed << " m\n";
  EXPECT_LE(distributed, 2.0 * single);
  EXPECT_TRUE(Trace::read(dir / "run" / "robots.csv").of("left").front().contains("x_look"));
  EXPECT_FALSE(Trace::read(dir / "launch" / "robots.csv").of("left").front().contains("x_look"));
}

/// Three UWB tags per robot (uwb.tags), fused range by range, with lost ranges: the world sends one
/// UwbRanges per tag (the tag in the frame_id) and each node fuses them in the simulator's order, so the
/// launch computes what `formation run` computes, to the last digits of the messages' conversions.
TEST(DdsRuntime, SeveralTagsPerRobotAreFusedAsInTheSimulator) {
  const Scratch dir_scratch("tags");
  const std::filesystem::path& dir = dir_scratch.path();
  const std::string scenario = short_scenario_with(
      dir, "tags.yaml",
      "uwb:\n  tags: [[0.2, 0.1, 0.3], [-0.2, 0.1, 0.3], [0.0, -0.15, 0.25]]\n  loss_probability: 0.2\n"
      "ekf:\n  update: ranges\n");
  Processes processes(test_domain(12));
  processes.start("run", {kFormation, "run", scenario, "--out", (dir / "run").string(), "--no-report"});
  processes.start("launch", {kFormation, "launch", scenario, "--out", (dir / "launch").string(), "--no-report",
                             "--domain", std::to_string(processes.domain())});
  const auto run = processes.wait("run", 600.0);
  ASSERT_TRUE(run && run->success()) << processes.output("run");
  const auto launched = processes.wait("launch", 900.0);
  ASSERT_TRUE(launched.has_value()) << "launch did not finish";
  ASSERT_TRUE(launched->success()) << launched->describe();

  const nlohmann::json single = read_json(dir / "run" / "summary.json");
  const nlohmann::json distributed = read_json(dir / "launch" / "summary.json");
  std::cout << "three tags, formation distance error RMS: formation run " << single.at("formation_rms_error_m")
            << " m, four processes " << distributed.at("formation_rms_error_m") << " m\n";
  EXPECT_NEAR(distributed.at("formation_rms_error_m").get<double>(), single.at("formation_rms_error_m").get<double>(),
              1e-6);
  ASSERT_EQ(single.at("robots").size(), distributed.at("robots").size());
  for (std::size_t r = 0; r < single.at("robots").size(); ++r) {
    const nlohmann::json& a = single.at("robots")[r];
    const nlohmann::json& b = distributed.at("robots")[r];
    for (const char* figure : {"estimate_rmse_m", "uwb_rmse_m", "position_rmse_m"}) {
      EXPECT_NEAR(b.at(figure).get<double>(), a.at(figure).get<double>(), 1e-6) << a.at("name") << " " << figure;
    }
  }
  expect_every_step_as_the_run(dir, {"leader", "left", "right"});
  const nlohmann::json dds = read_json(dir / "launch" / "dds.json");
  for (const char* robot : {"leader", "left", "right"}) {
    EXPECT_EQ(robot_entry(dds, robot).at("missed_steps"), 0) << robot;
    EXPECT_EQ(robot_entry(dds, robot).at("node_dropped_messages"), 0) << robot << ": no UwbRanges refused";
  }
}

/// A tree (a column: each robot follows the one in front): a follower node hands its child the frame it steers to
/// on its leader_state, as the simulator's agents do, so the launch computes what `formation run` computes.
TEST(DdsRuntime, ATreeOfFollowersRunsInTheNodesAsInTheSimulator) {
  const Scratch dir_scratch("tree");
  const std::filesystem::path& dir = dir_scratch.path();
  const std::string scenario = short_scenario_with(dir, "tree.yaml",
                                                   "formation:\n  followers:\n    - {name: second, x: -3.0, y: 0.0}\n"
                                                   "    - {name: third, x: -3.0, y: 0.0, leader: second}\n");
  Processes processes(test_domain(14));
  ASSERT_NO_FATAL_FAILURE(run_and_launch(processes, dir, scenario));
  expect_formation_rms_as_run(dir, "a column of three");
  expect_every_step_as_the_run(dir, {"leader", "second", "third"});
}

/// A parent's broadcasts at a rate of their own (control.broadcast_rate 25 Hz: every 4th step, while the
/// UWB fixes come every 10th): the nodes broadcast and wait on the simulator's steps (broadcasts_at), so
/// the launch computes what `formation run` computes.
TEST(DdsRuntime, ABroadcastRateOfItsOwnRunsInTheNodesAsInTheSimulator) {
  const Scratch dir_scratch("broadcast-rate");
  const std::filesystem::path& dir = dir_scratch.path();
  const std::string scenario = short_scenario_with(dir, "rate.yaml", "control:\n  broadcast_rate: 25\n");
  Processes processes(test_domain(21));
  ASSERT_NO_FATAL_FAILURE(run_and_launch(processes, dir, scenario));
  expect_formation_rms_as_run(dir, "broadcasts at 25 Hz");
  expect_every_step_as_the_run(dir, {"leader", "left", "right"});
}

/// A parent's state every control step (control.broadcast_rate 100) with the safety filter on: a
/// follower's step after a ranging step then needs its parent's state as well as the neighbours' states
/// of the ranging step. The receive thread prepares that step (the neighbours' states handed to the
/// agent) when only the parent's state is missing; the step stays complete once prepared, so no node
/// waits out a timeout for states it has already used, and every step is answered as `formation run`'s.
TEST(DdsRuntime, ABroadcastEveryStepWithTheSafetyFilterWaitsOutNoTimeout) {
  const Scratch dir_scratch("broadcast-every-step");
  const std::filesystem::path& dir = dir_scratch.path();
  const std::string scenario =
      short_scenario_with(dir, "every-step.yaml", "control:\n  broadcast_rate: 100\nsafety:\n  enabled: true\n", 3.0);
  Processes processes(test_domain(22));
  ASSERT_NO_FATAL_FAILURE(run_and_launch(processes, dir, scenario));
  // READY waits for every neighbour's reader to match, so not even the first step's states are lost.
  EXPECT_EQ(processes.output("launch").find("going on without waiting"), std::string::npos) << processes.output("launch");
  const nlohmann::json dds = read_json(dir / "launch" / "dds.json");
  for (const char* robot : {"leader", "left", "right"}) EXPECT_EQ(robot_entry(dds, robot).at("missed_steps"), 0);
  expect_every_step_as_the_run(dir, {"leader", "left", "right"});
}

/// A follower pushed past its neighbour in a tight triangle, whose way back goes through it (the case of
/// tests/sim/test_safety_runs): the nodes hear each other on /<robot>/neighbor_state, so their filters keep
/// the robots apart as the single process's do, with the same safety figures.
TEST(DdsRuntime, APushThatWouldCollideIsKeptApartAsInTheSimulator) {
  const Scratch dir_scratch("safety");
  const std::filesystem::path& dir = dir_scratch.path();
  {
    std::ofstream out(dir / "push.yaml");
    out << "leader:\n  goal: {x: 12.0, y: 0.0, heading_deg: 0.0}\nformation:\n  side: 1.2\n"
           "robot:\n  min_separation: 1.0\nsim:\n  settle_time: 15.0\n"
           "faults:\n  pushes: [{robot: right, time: 4.0, dx: 0.0, dy: 2.4}]\n";
  }
  const std::string scenario = (dir / "push.yaml").string();
  Processes processes(test_domain(11));
  ASSERT_NO_FATAL_FAILURE(run_and_launch(processes, dir, scenario));
  const nlohmann::json single = read_json(dir / "run" / "summary.json");
  const nlohmann::json distributed = read_json(dir / "launch" / "summary.json");
  const nlohmann::json& a = single.at("safety");
  const nlohmann::json& b = distributed.at("safety");
  std::cout << "safety: formation run " << a.dump() << "\nthree nodes " << b.dump() << "\n";
  EXPECT_EQ(single.at("collisions").at("count"), 0);
  EXPECT_EQ(distributed.at("collisions").at("count"), 0);
  ASSERT_GT(a.at("interventions").get<int>(), 0);
  // The nodes run the same agents on the same measurements in the simulator's order: the same steps and
  // deadlocks; the distances differ in the last digits of the messages' conversions (measured: 1e-9 m).
  EXPECT_EQ(b.at("interventions"), a.at("interventions"));
  EXPECT_EQ(b.at("blocked"), a.at("blocked"));
  EXPECT_EQ(b.at("deadlocks"), a.at("deadlocks"));
  ASSERT_TRUE(a.contains("min_distance_m") && b.contains("min_distance_m"));
  EXPECT_NEAR(b.at("min_distance_m").get<double>(), a.at("min_distance_m").get<double>(), 1e-6);
  EXPECT_NEAR(b.at("max_dv_mps").get<double>(), a.at("max_dv_mps").get<double>(), 1e-6);
  const nlohmann::json dds = read_json(dir / "launch" / "dds.json");
  for (const char* robot : {"leader", "left", "right"}) EXPECT_EQ(robot_entry(dds, robot).at("missed_steps"), 0);
}

/// The short scenario's world and three nodes, started one by one on the test's domain, every process at
/// `rate` as `formation launch` starts them (0: lock step).
void start_formation(Processes& processes, const std::filesystem::path& out, double rate) {
  const std::string paced = std::to_string(rate);
  processes.node("world", {"world", kShortScenario, "--out", out.string(), "--rate", paced, "--no-report"});
  processes.node("leader", {"leader", kShortScenario, "--robot", "leader", "--rate", paced});
  processes.node("left", {"follower", kShortScenario, "--robot", "left", "--rate", paced});
  processes.node("right", {"follower", kShortScenario, "--robot", "right", "--rate", paced});
}

/// A process's resident memory (VmRSS of /proc/<pid>/status), kB; 0 when it cannot be read.
long resident_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  }
  return 0;
}

/// The time of the last complete row (ended by a newline) of a robots.csv being written; −1 for none.
double last_row_time(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t end = text.rfind('\n');
  if (end == std::string::npos || end == 0) return -1.0;
  const std::size_t start = text.rfind('\n', end - 1);
  if (start == std::string::npos) return -1.0;                                      // the header alone
  return std::stod(text.substr(start + 1, text.find(',', start + 1) - start - 1));  // t is the first column
}

/// The world hands each step to the run session as it happens, as `formation run` does: a third of the
/// way through the run its stage (next to --out, until the run completes) already holds plan.json,
/// plan.csv and robots.csv up to the step being run, and no summary yet; from then to the end its
/// resident memory stays within a bound that the run's records would exceed several times over.
TEST(DdsRuntime, TheWorldStreamsItsFilesAsTheRunGoes) {
  // Under AddressSanitizer freed memory waits in a quarantine (256 MB by default) before it is reused, which
  // the resident memory would measure instead of the world: the processes of this test run without it.
  const char* asan = std::getenv("ASAN_OPTIONS");
  setenv("ASAN_OPTIONS", ((asan != nullptr ? std::string(asan) + ":" : std::string()) + "quarantine_size_mb=0").c_str(),
         1);
  const Scratch dir_scratch("stream");
  const std::filesystem::path out = dir_scratch.path() / "out";
  Processes processes(test_domain(13));
  SimClock clock(processes.domain());
  start_formation(processes, out, 0.0);
  ASSERT_TRUE(clock.wait_until(25.0, 120.0, processes)) << "the run did not reach t = 25 s";
  const long early_kb = resident_kb(processes["world"].pid());
  const std::filesystem::path stage = dir_scratch.path() / (".out.tmp-" + std::to_string(processes["world"].pid()));
  EXPECT_TRUE(std::filesystem::is_regular_file(stage / "plan.json")) << stage;
  EXPECT_TRUE(std::filesystem::is_regular_file(stage / "plan.csv"));
  EXPECT_FALSE(std::filesystem::exists(stage / "summary.json"));
  EXPECT_FALSE(std::filesystem::exists(out)) << "the output folder appears only when the run completes";
  // Written row by row: the rows reach the last second or so (the stream's buffer holds the rest).
  EXPECT_GT(last_row_time(stage / "robots.csv"), 20.0) << "robots.csv at t = " << clock.now() << " s";
  ASSERT_TRUE(clock.wait_until(72.0, 120.0, processes)) << "the run did not reach t = 72 s";
  const long late_kb = resident_kb(processes["world"].pid());
  const auto world = processes.wait("world", 120.0);
  ASSERT_TRUE(world && world->success()) << processes.output("world");
  for (const char* node : {"leader", "left", "right"}) ASSERT_TRUE(processes.wait(node, 30.0)) << node;
  // Between the two readings the world takes 4 700 steps: kept in memory until the end, the run would
  // grow it by about 12 MB (2.7 kB a step, measured); streamed, what grows is only the report's points
  // up to their bound (measured: +0.8 MB in Release, +1.8 MB under the sanitizers without the quarantine).
  std::cout << "world resident memory: " << early_kb << " kB at t = 25 s, " << late_kb << " kB at t = 72 s\n";
  ASSERT_GT(early_kb, 0);
  EXPECT_LT(late_kb - early_kb, 4096) << "kB";
  for (const char* file : {"plan.json", "plan.csv", "robots.csv", "summary.json", "dds.json"}) {
    EXPECT_TRUE(std::filesystem::is_regular_file(out / file)) << file;
  }
  EXPECT_FALSE(std::filesystem::exists(stage));
}

TEST(DdsRuntime, KilledLeaderStopsTheFollowersAndARestartedLeaderResumes) {
  const Scratch dir_scratch("kill");
  const std::filesystem::path& dir = dir_scratch.path();
  Processes processes(test_domain(2));
  SimClock clock(processes.domain());
  start_formation(processes, dir, 3.0);  // paced, so that the kill and the restart land mid-run
  const double kill_at = 15.0;
  const double restart_at = 27.0;
  ASSERT_TRUE(clock.wait_until(kill_at, 120.0, processes)) << "the run did not reach t = " << kill_at << " s";
  processes["leader"].send(SIGKILL);
  const auto killed = processes.wait("leader", 10.0);
  ASSERT_TRUE(killed && killed->signaled);
  ASSERT_TRUE(clock.wait_until(restart_at, 120.0, processes));
  processes.node("leader", {"leader", kShortScenario, "--robot", "leader", "--rate", "3"});
  const auto world = processes.wait("world", 300.0);
  ASSERT_TRUE(world && world->success()) << "world: " << (world ? world->describe() : "still running");
  for (const char* name : {"leader", "left", "right"}) {
    const auto status = processes.wait(name, 30.0);
    EXPECT_TRUE(status && status->success()) << name << ": " << (status ? status->describe() : "still running");
  }

  const Scenario scenario = io::load_scenario(kShortScenario);
  const nlohmann::json dds = read_json(dir / "dds.json");
  const std::vector<double> lost = event_times(dds, "leader", "lost");
  const std::vector<double> rejoined = event_times(dds, "leader", "rejoined");
  ASSERT_EQ(lost.size(), 1U) << dds.dump(2);
  ASSERT_EQ(rejoined.size(), 1U) << dds.dump(2);
  const double t_lost = lost.front();
  const double t_back = rejoined.front();
  std::cout << "leader lost at t = " << t_lost << " s, back at t = " << t_back << " s\n";
  ASSERT_GT(t_back, t_lost + 5.0) << "too short an outage to see the robots at rest";

  // The failsafe bound: a follower moving at v when its leader's last state was sent stops within
  // leader_timeout + v / max_decel, after at most v·leader_timeout + v²/(2·max_decel).
  const double timeout = scenario.control.parent_timeout;
  const double decel = scenario.control.max_decel;
  const double dt = scenario.sim.dt;
  const Trace trace = Trace::read(dir / "robots.csv");
  for (const std::string robot : {"left", "right", "leader"}) {
    const auto& rows = trace.of(robot);
    const auto at = [&](double t) -> const std::map<std::string, std::string>& {
      return rows.at(static_cast<std::size_t>(std::lround(t / dt)));
    };
    // The leader's last answer (its broadcasts stop there or before): in real time the world declares a
    // node lost once it has been silent for leader_timeout.
    const double t_last = t_lost - timeout - dt;
    const double v0 = std::abs(num(at(t_last), "v"));
    const double stop_by = t_last + timeout + v0 / decel + 0.3;  // + the motors' lag
    const double bound = v0 * timeout + v0 * v0 / (2.0 * decel) + 0.1;
    const double x0 = num(at(t_last), "x");
    const double y0 = num(at(t_last), "y");
    double travelled = 0.0;
    for (double t = t_last; t <= t_back - 1.0; t += dt)
      travelled = std::max(travelled, std::hypot(num(at(t), "x") - x0, num(at(t), "y") - y0));
    EXPECT_LE(travelled, bound) << robot << " travelled " << travelled << " m after the leader fell silent (v = " << v0
                                << ")";
    const double xs = num(at(stop_by), "x");
    const double ys = num(at(stop_by), "y");
    for (double t = stop_by; t <= t_back - 1.0; t += dt) {
      const auto& row = at(t);
      ASSERT_LT(std::abs(num(row, "v")), 0.01) << robot << " moves at t = " << t;
      ASSERT_LT(std::hypot(num(row, "x") - xs, num(row, "y") - ys), 0.01) << robot << " moved by t = " << t;
      if (robot != "leader") {
        ASSERT_EQ(row.at("status"), "leader_lost") << robot << " at t = " << t;
      }
    }
  }

  // After the restart the leader resumes its plan and the followers rejoin: tracking again, and back
  // in formation at the end.
  for (const std::string robot : {"left", "right"}) {
    const auto& rows = trace.of(robot);
    bool tracking = false;
    for (std::size_t k = static_cast<std::size_t>(std::lround(t_back / dt)); k < rows.size(); ++k) {
      tracking = tracking || rows[k].at("status") == "tracking";
    }
    EXPECT_TRUE(tracking) << robot << " never tracked again";
  }
  const Plan plan = plan_scenario(scenario);
  for (std::size_t r = 0; r < plan.robots.size(); ++r) {
    const RobotPlan& robot = plan.robots[r];
    const auto& last = trace.of(robot.name).back();
    const ReferenceState goal = reference_at(plan, r, plan.leader.duration());
    EXPECT_LT(std::hypot(num(last, "x") - goal.x, num(last, "y") - goal.y), 0.5)
        << robot.name << " did not reach its goal";
  }
  const nlohmann::json summary = read_json(dir / "summary.json");
  for (const auto& pair : summary.at("pairs")) {
    // The last sample's distance against the desired one, from the trace.
    const auto& a = trace.of(pair.at("a").get<std::string>()).back();
    const auto& b = trace.of(pair.at("b").get<std::string>()).back();
    const double distance = std::hypot(num(a, "x") - num(b, "x"), num(a, "y") - num(b, "y"));
    EXPECT_NEAR(distance, pair.at("desired_m").get<double>(), 0.3) << pair.dump();
  }
  EXPECT_NE(processes.output("leader").find("joined the run"), std::string::npos);
  EXPECT_NE(processes.output("left").find("braking to a stop"), std::string::npos)
      << "a follower says it lost its leader";
  EXPECT_NE(processes.output("left").find("rejoining the formation"), std::string::npos);
  EXPECT_NE(processes.output("world").find("leader: no answer"), std::string::npos) << "the world says it lost a peer";
}

/// short.yaml cut to its first `seconds` of simulated time, in `dir`.
std::string short_scenario_of(const std::filesystem::path& dir, double seconds) {
  return short_scenario_with(dir, "cut.yaml", "", seconds);
}

/// Lock step under emulated loss on every reader of every process: each lost message costs its step at
/// most the bounded wait, and the run completes with every step accounted for.
TEST(DdsRuntime, LockStepCompletesUnderInjectedLoss) {
  const Scratch dir_scratch("lossy-lockstep");
  const std::filesystem::path& dir = dir_scratch.path();
  const std::string scenario = short_scenario_of(dir, 5.0);
  Processes processes(test_domain(11));
  processes.start("launch", {kFormation, "launch", scenario, "--out", (dir / "launch").string(), "--no-report",
                             "--domain", std::to_string(processes.domain()), "--reply-timeout", "0.02", "--link",
                             "loss=0.1,seed=26"});
  const auto launched = processes.wait("launch", 600.0);
  ASSERT_TRUE(launched.has_value()) << "launch did not finish";
  ASSERT_TRUE(launched->success()) << launched->describe();
  const nlohmann::json dds = read_json(dir / "launch" / "dds.json");
  const std::size_t steps = dds.at("steps").get<std::size_t>();
  EXPECT_EQ(steps, 501U);
  EXPECT_NE(dds.at("link").get<std::string>().find("loss=0.1,"), std::string::npos) << dds.at("link");
  std::uint64_t missed = 0;
  const Trace trace = Trace::read(dir / "launch" / "robots.csv");
  for (const char* robot : {"leader", "left", "right"}) {
    const nlohmann::json entry = robot_entry(dds, robot);
    EXPECT_EQ(entry.at("answered_steps").get<std::uint64_t>() + entry.at("missed_steps").get<std::uint64_t>(), steps);
    missed += entry.at("missed_steps").get<std::uint64_t>();
    EXPECT_EQ(trace.of(robot).size(), steps) << robot;
    for (const auto& row : trace.of(robot)) ASSERT_TRUE(std::isfinite(num(row, "x")) && std::isfinite(num(row, "y")));
    std::ifstream log(dir / "launch" / "logs" / (std::string(robot) + ".log"));
    std::stringstream text;
    text << log.rdbuf();
    EXPECT_NE(text.str().find("emulated link: samples lost"), std::string::npos) << robot << ":\n" << text.str();
  }
  std::cout << "lock step at 10 % loss: " << missed << " of " << 3 * steps << " answers missed\n";
  EXPECT_GT(missed, 0U) << "the loss never cost a step";
}

/// A follower that hears its leader's states in bursts of loss (a Gilbert–Elliott link on that topic only)
/// brakes within max_decel whenever it hears nothing for leader_timeout, and rejoins when states come back.
TEST(DdsRuntime, FollowerWithoutItsLeadersStatesBrakesAndRejoins) {
  const Scratch dir_scratch("lossy-bursts");
  const std::filesystem::path& dir = dir_scratch.path();
  Processes processes(test_domain(12));
  const std::vector<std::string> fast{"--reply-timeout", "0.1"};
  const auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), fast.begin(), fast.end());
    return args;
  };
  processes.node("world", with({"world", kShortScenario, "--out", dir.string(), "--no-report"}));
  processes.node("leader", with({"leader", kShortScenario, "--robot", "leader"}));
  processes.node("left", with({"follower", kShortScenario, "--robot", "left", "--link",
                               "topic=leader/leader_state,p_good_bad=0.05,p_bad_good=0.05,loss_bad=1,seed=3"}));
  processes.node("right", with({"follower", kShortScenario, "--robot", "right"}));
  const auto world = processes.wait("world", 600.0);
  ASSERT_TRUE(world && world->success()) << "world: " << (world ? world->describe() : "still running");
  for (const char* name : {"leader", "left", "right"}) {
    const auto status = processes.wait(name, 30.0);
    EXPECT_TRUE(status && status->success()) << name << ": " << (status ? status->describe() : "still running");
  }
  const Scenario scenario = io::load_scenario(kShortScenario);
  const double decel = scenario.control.max_decel;
  const double dt = scenario.sim.dt;
  const Trace trace = Trace::read(dir / "robots.csv");
  for (const auto& row : trace.of("right")) ASSERT_NE(row.at("status"), "leader_lost") << "right hears its leader";
  // Every stretch of leader_lost: the command's speed never grows, falls by at most max_decel·dt a step,
  // and reaches 0 once the stretch is long enough to brake from where it began.
  const auto& rows = trace.of("left");
  std::size_t stretches = 0;
  std::size_t stopped = 0;
  for (std::size_t k = 1; k < rows.size(); ++k) {
    if (rows[k].at("status") != "leader_lost" || rows[k - 1].at("status") == "leader_lost") continue;
    ++stretches;
    const double from = std::abs(num(rows[k - 1], "v_cmd"));
    std::size_t end = k;
    for (; end < rows.size() && rows[end].at("status") == "leader_lost"; ++end) {
      const double before = std::abs(num(rows[end - 1], "v_cmd"));
      const double now = std::abs(num(rows[end], "v_cmd"));
      ASSERT_LE(now, before + 1e-12) << "t = " << num(rows[end], "t");
      ASSERT_LE(before - now, decel * dt * (1.0 + 1e-9) + 1e-12) << "t = " << num(rows[end], "t");
    }
    if (static_cast<double>(end - k) * dt > from / decel + dt) {
      EXPECT_EQ(num(rows[end - 1], "v_cmd"), 0.0) << "still moving at t = " << num(rows[end - 1], "t");
      ++stopped;
    }
  }
  std::cout << "left lost its leader " << stretches << " times, braked to a stop " << stopped << " times\n";
  EXPECT_GE(stretches, 3U);
  EXPECT_NE(processes.output("left").find("braking to a stop"), std::string::npos);
  EXPECT_NE(processes.output("left").find("rejoining the formation"), std::string::npos);
  EXPECT_NE(processes.output("left").find("rode out"), std::string::npos);
  EXPECT_EQ(processes.output("right").find("braking to a stop"), std::string::npos);
}

/// Gilbert–Elliott bursts of 30 % on the leader's states only (spells of 4 samples on average): sent every
/// control step (the default), a spell is a gap of 0.04 s on average, which the followers ride out on
/// their extrapolation without braking; the same link at control.broadcast_rate: 10 makes spells of
/// 0.4 s, and those longer than leader_timeout brake them. Lock step, so that the samples lost are the
/// same in every run.
TEST(DdsRuntime, FollowersAtTheControlRateRideOutBurstsOfTheirLeadersStates) {
  const Scratch dir_scratch("bursts-rate");
  const std::filesystem::path& dir = dir_scratch.path();
  const std::string ten_hz = short_scenario_with(dir, "ten_hz.yaml", "control:\n  broadcast_rate: 10\n", 20.0);
  const std::string every_step = short_scenario_of(dir, 20.0);  // the default: every control step
  Processes processes(test_domain(22));
  const std::string link = "topic=leader/leader_state,p_good_bad=0.107143,p_bad_good=0.25,loss_bad=1,seed=26";
  const auto launch = [&](const std::string& name, const std::string& scenario) {
    processes.start(name, {kFormation, "launch", scenario, "--out", (dir / name).string(), "--no-report", "--domain",
                           std::to_string(processes.domain()), "--reply-timeout", "0.02", "--link", link});
    const auto launched = processes.wait(name, 600.0);
    ASSERT_TRUE(launched.has_value()) << name << " did not finish";
    ASSERT_TRUE(launched->success()) << launched->describe();
  };
  const auto braked = [&](const std::string& name, const char* robot) {
    const Trace trace = Trace::read(dir / name / "robots.csv");
    std::size_t steps = 0;
    for (const auto& row : trace.of(robot)) steps += row.at("status") == "leader_lost";
    return steps;
  };
  const auto log_of = [&](const std::string& name, const char* robot) {
    std::ifstream log(dir / name / "logs" / (std::string(robot) + ".log"));
    std::stringstream text;
    text << log.rdbuf();
    return text.str();
  };
  ASSERT_NO_FATAL_FAILURE(launch("every-step", every_step));
  for (const char* robot : {"left", "right"}) {
    EXPECT_EQ(braked("every-step", robot), 0U) << robot;
    const std::string log = log_of("every-step", robot);
    EXPECT_NE(log.find("emulated link: samples lost rt/leader/leader_state"), std::string::npos) << robot << log;
    EXPECT_NE(log.find("rode out"), std::string::npos) << robot << log;
    EXPECT_EQ(log.find("braking to a stop"), std::string::npos) << robot << log;
  }
  ASSERT_NO_FATAL_FAILURE(launch("ten-hz", ten_hz));
  const std::size_t at_ten_hz = braked("ten-hz", "left") + braked("ten-hz", "right");
  std::cout << "30 % bursts of the leader's states: braking steps 0 at the control rate, " << at_ten_hz
            << " at 10 Hz\n";
  EXPECT_GT(at_ten_hz, 0U);
}

TEST(DdsRuntime, FloodOfMalformedMessagesIsDroppedAndCounted) {
  const Scratch dir_scratch("flood");
  const std::filesystem::path& dir = dir_scratch.path();
  const Scratch clean_dir_scratch("flood-reference");
  const std::filesystem::path& clean_dir = clean_dir_scratch.path();
  Processes processes(test_domain(3));
  processes.start("run", {kFormation, "run", kShortScenario, "--out", clean_dir.string(), "--no-report"});
  SimClock clock(processes.domain());
  start_formation(processes, dir, 0.0);  // lock step, exact: what `formation run` computes
  Writer<FrameBroadcastMsg> states(clock.participant(), topic_name("leader", RobotTopic::frame_broadcast),
                                   QosProfile::ros_default);
  Writer<TwistMsg> commands(clock.participant(), topic_name("left", RobotTopic::cmd_vel), QosProfile::ros_default);
  Writer<JointStateMsg> joints(clock.participant(), topic_name("right", RobotTopic::joint_states),
                               QosProfile::ros_default);
  ASSERT_TRUE(clock.wait_until(10.0, 120.0, processes));
  ASSERT_EQ(states.matched(), 2U) << "both followers read the leader's state";
  ASSERT_GE(commands.matched(), 1U);
  ASSERT_GE(joints.matched(), 1U);

  // Four kinds of bad leader state (NaN, a time in the past, an impossible speed, a time ahead of
  // the clock), two of bad command (NaN, a wheel beyond its limit), one of bad encoders (unknown
  // joint names): kPerKind of each, paced so that no reader's history (keep last 10) overflows even
  // when a node is descheduled for tens of milliseconds on a loaded machine: four leader states per 20 ms.
  constexpr int kPerKind = 50;
  int sent_states = 0;
  int sent_commands = 0;
  int sent_joints = 0;
  JointStateBuffer joint_buffer;
  char wrong[] = "front_wheel_joint";
  for (int i = 0; i < kPerKind; ++i) {
    const double now = clock.now();
    FrameBroadcast nan{now, {20.0, 10.0, 0.0}, 1.0, 0.0, 0.0, 0.0};
    nan.pose.x = std::numeric_limits<double>::quiet_NaN();
    const FrameBroadcast past{1.0, {20.0, 10.0, 0.0}, 1.0, 0.0, 0.0, 0.0};
    const FrameBroadcast fast{now, {20.0, 10.0, 0.0}, 40.0, 0.0, 0.0, 0.0};
    const FrameBroadcast future{now + 30.0, {20.0, 10.0, 0.0}, 1.0, 0.0, 0.0, 0.0};
    for (const FrameBroadcast& state : {nan, past, fast, future})
      sent_states += states.write(make_frame_broadcast(state)) ? 1 : 0;
    sent_commands += commands.write(make_twist({std::numeric_limits<double>::quiet_NaN(), 0.0})) ? 1 : 0;
    sent_commands += commands.write(make_twist({9.0, 0.0})) ? 1 : 0;
    JointStateMsg msg = make_joint_state(now, {0.1, 0.1}, 0.1, joint_buffer);
    joint_buffer.names[0] = wrong;
    sent_joints += joints.write(msg) ? 1 : 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    processes.pump();
  }
  const auto world = processes.wait("world", 300.0);
  ASSERT_TRUE(world && world->success());
  for (const char* name : {"leader", "left", "right", "run"}) {
    const auto status = processes.wait(name, 60.0);
    EXPECT_TRUE(status && status->success()) << name;
  }

  const nlohmann::json dds = read_json(dir / "dds.json");
  const auto dropped_by = [&](const std::string& robot) {
    return robot_entry(dds, robot).at("node_dropped_messages").get<double>();
  };
  std::cout << "sent " << sent_states << " leader states, " << sent_commands << " commands, " << sent_joints
            << " joint states; dropped by left " << dropped_by("left") << ", by right " << dropped_by("right")
            << ", by the world " << robot_entry(dds, "left").at("world_dropped_messages").dump() << "\n";
  // Each follower sees every bad state; right also the bad encoders. A few may be lost to a full
  // reader history on a loaded machine, none may be counted twice.
  EXPECT_GE(dropped_by("left"), 0.9 * sent_states);
  EXPECT_LE(dropped_by("left"), sent_states);
  EXPECT_GE(dropped_by("right"), 0.9 * (sent_states + sent_joints));
  EXPECT_LE(dropped_by("right"), sent_states + sent_joints);
  EXPECT_EQ(dropped_by("leader"), 0);
  const double world_dropped = robot_entry(dds, "left").at("world_dropped_messages").at("total").get<double>();
  EXPECT_GE(world_dropped, 0.9 * sent_commands);
  EXPECT_LE(world_dropped, sent_commands);

  // Never acted on: the run is the one `formation run` computes, within a centimetre.
  const nlohmann::json flooded = read_json(dir / "summary.json");
  const nlohmann::json clean = read_json(clean_dir / "summary.json");
  EXPECT_NEAR(flooded.at("formation_rms_error_m").get<double>(), clean.at("formation_rms_error_m").get<double>(), 0.01);
  const Trace trace = Trace::read(dir / "robots.csv");
  const Trace reference = Trace::read(clean_dir / "robots.csv");
  for (const std::string robot : {"leader", "left", "right"}) {
    const double worst = worst_deviation(trace, reference, robot);
    EXPECT_LT(worst, 0.01) << robot << " deviates from formation run by " << worst << " m";
  }
}

/// Two launches of the short scenario at once on one domain (two users of one host on domain 0): each
/// run carries its own id and hears only itself, so both complete and both compute what `formation
/// run` computes, as the flood test bounds it; each ignored the other's messages, which shows they met.
/// Nine processes share the machine: a reply timeout of 10 s keeps a descheduled process from missing
/// a step, so that any difference would be the other run's doing.
TEST(DdsRuntime, TwoLaunchesOnOneDomainDoNotHearEachOther) {
  const Scratch dir_scratch("two-launches");
  const std::filesystem::path& dir = dir_scratch.path();
  Processes processes(test_domain(10));
  processes.start("run", {kFormation, "run", kShortScenario, "--out", (dir / "run").string(), "--no-report"});
  for (const char* name : {"a", "b"}) {
    processes.start(name, {kFormation, "launch", kShortScenario, "--out", (dir / name).string(), "--domain",
                           std::to_string(processes.domain()), "--no-report", "--reply-timeout", "10"});
  }
  for (const char* name : {"run", "a", "b"}) {
    const auto status = processes.wait(name, 600.0);
    ASSERT_TRUE(status.has_value()) << name << " did not finish";
    ASSERT_TRUE(status->success()) << name << ": " << status->describe();
  }
  const nlohmann::json clean = read_json(dir / "run" / "summary.json");
  const Trace reference = Trace::read(dir / "run" / "robots.csv");
  std::set<std::string> run_ids;
  for (const char* name : {"a", "b"}) {
    SCOPED_TRACE(std::string("launch ") + name);
    const nlohmann::json summary = read_json(dir / name / "summary.json");
    EXPECT_NEAR(summary.at("formation_rms_error_m").get<double>(), clean.at("formation_rms_error_m").get<double>(),
                0.01);
    const Trace trace = Trace::read(dir / name / "robots.csv");
    const nlohmann::json dds = read_json(dir / name / "dds.json");
    run_ids.insert(dds.at("run_id").get<std::string>());
    EXPECT_NE(processes.output(name).find("run " + dds.at("run_id").get<std::string>()), std::string::npos);
    double other_run = 0.0;
    for (const std::string robot : {"leader", "left", "right"}) {
      ASSERT_EQ(trace.of(robot).size(), reference.of(robot).size()) << robot;
      const double worst = worst_deviation(trace, reference, robot);
      EXPECT_LT(worst, 0.01) << robot << " deviates from formation run by " << worst << " m";
      const nlohmann::json entry = robot_entry(dds, robot);
      EXPECT_EQ(entry.at("node_dropped_messages"), 0) << robot << ": nothing of the other run counts as malformed";
      EXPECT_EQ(entry.at("world_dropped_messages").at("total"), 0) << robot;
      EXPECT_EQ(entry.at("missed_steps"), 0) << robot;
      other_run += entry.at("other_run_messages").get<double>();
    }
    EXPECT_GT(other_run, 0.0) << "the two runs did not overlap on the domain";
  }
  EXPECT_EQ(run_ids.size(), 2U) << "each launch chose a run id of its own";
}

/// A run id that USER_DATA cannot carry is refused before anything starts, by launch and by node.
TEST(DdsRuntime, RunIdThatUserDataCannotCarryIsRefused) {
  Processes processes(test_domain(11));
  processes.start("launch", {kFormation, "launch", "--run-id", "a;b", "--out", "unused-run-id"});
  processes.start("node", {kFormation, "node", "leader", "--run-id", "a=b"});
  for (const auto& [name, id] : {std::pair{"launch", "a;b"}, std::pair{"node", "a=b"}}) {
    const auto status = processes.wait(name, 30.0);
    ASSERT_TRUE(status.has_value()) << name;
    EXPECT_EQ(status->code, 1) << name;
    EXPECT_NE(processes.output(name).find(std::string("error: --run-id: \"") + id +
                                          "\" is not a run id (at most 64 letters, digits, '_' and '-')"),
              std::string::npos)
        << processes.output(name);
  }
  EXPECT_EQ(processes.output("launch").find("robots and the world on DDS domain"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists("unused-run-id"));
}

/// The launch's own report of the pids it started.
std::map<std::string, pid_t> started_pids(const std::string& output) {
  std::map<std::string, pid_t> pids;
  std::istringstream lines(output);
  for (std::string line; std::getline(lines, line);) {
    const std::string marker = "launch: started ";
    const auto at = line.find(marker);
    if (at == std::string::npos) continue;
    const std::string rest = line.substr(at + marker.size());
    const auto open = rest.find(" (pid ");
    pids[rest.substr(0, open)] = static_cast<pid_t>(std::stol(rest.substr(open + 6)));
  }
  return pids;
}

bool gone(pid_t pid) { return kill(pid, 0) != 0 && errno == ESRCH; }

/// The short scenario launched at --rate 4 into `dir` and, once its clock has passed 5 s, stopped by
/// stop(pids of the processes it started, by name): launch's exit status, once every process it started
/// is checked to be gone (none if launch did not stop).
template <typename Stop>
std::optional<ExitStatus> stop_a_launch(Processes& processes, const std::filesystem::path& dir, Stop stop) {
  SimClock clock(processes.domain());
  processes.start("launch", {kFormation, "launch", kShortScenario, "--out", dir.string(), "--domain",
                             std::to_string(processes.domain()), "--rate", "4", "--no-report"});
  EXPECT_TRUE(clock.wait_until(5.0, 120.0, processes)) << "the launch's clock did not reach 5 s";
  processes.pump();
  const auto pids = started_pids(processes.output("launch"));
  EXPECT_EQ(pids.size(), 4U) << processes.output("launch");
  if (pids.size() != 4U) return std::nullopt;
  stop(pids);
  const auto status = processes.wait("launch", 60.0);
  EXPECT_TRUE(status.has_value()) << "launch did not stop";
  for (const auto& [name, pid] : pids) EXPECT_TRUE(gone(pid)) << name << " (pid " << pid << ") still exists";
  return status;
}

TEST(DdsRuntime, LaunchStopsEveryProcessWhenOneDies) {
  const Scratch dir("launch-death");
  Processes processes(test_domain(4));
  const auto status = stop_a_launch(processes, dir.path(), [](const auto& pids) { kill(pids.at("right"), SIGKILL); });
  ASSERT_TRUE(status.has_value());
  EXPECT_FALSE(status->success());
  EXPECT_NE(processes.output("launch").find("right"), std::string::npos);
}

TEST(DdsRuntime, LaunchStopsEveryProcessOnSigint) {
  const Scratch dir("launch-sigint");
  Processes processes(test_domain(5));
  const auto status = stop_a_launch(processes, dir.path(), [&](const auto&) { processes["launch"].send(SIGINT); });
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(status->code, 130) << status->describe();
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "summary.json")) << "an interrupted run writes no results";
}

/// One entry of a DCPS builtin topic as a ROS 2 graph cache sees it.
struct BuiltinEndpoint {
  Gid participant;
  std::string topic;
  std::string type;
  std::string user_data;
  dds_durability_kind_t durability{DDS_DURABILITY_VOLATILE};
};

std::string user_data_of(const dds_qos_t* qos) {
  void* data = nullptr;
  std::size_t size = 0;
  if (qos == nullptr || !dds_qget_userdata(qos, &data, &size)) return {};
  std::string text(static_cast<const char*>(data), size);
  dds_free(data);
  return text;
}

Gid to_gid(const dds_guid_t& guid) {
  Gid gid{};
  std::memcpy(gid.data(), guid.v, gid.size());
  return gid;
}

/// The alive endpoints (DCPSPublication or DCPSSubscription) by GUID.
std::map<Gid, BuiltinEndpoint> read_endpoints(dds_entity_t reader) {
  std::map<Gid, BuiltinEndpoint> endpoints;
  void* samples[512] = {nullptr};
  dds_sample_info_t infos[512];
  const dds_return_t count = dds_read(reader, samples, infos, 512, 512);
  for (dds_return_t i = 0; i < count; ++i) {
    if (!infos[i].valid_data || infos[i].instance_state != DDS_ALIVE_INSTANCE_STATE) continue;
    const auto* sample = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
    BuiltinEndpoint endpoint{to_gid(sample->participant_key), sample->topic_name, sample->type_name,
                             user_data_of(sample->qos)};
    dds_durability_kind_t durability{};
    if (sample->qos != nullptr && dds_qget_durability(sample->qos, &durability)) endpoint.durability = durability;
    endpoints.emplace(to_gid(sample->key), std::move(endpoint));
  }
  if (count > 0) static_cast<void>(dds_return_loan(reader, samples, count));
  return endpoints;
}

std::string ros_name_of(const std::string& dds_name) {
  for (const MessageType& type : message_types()) {
    if (type.dds_name == dds_name) return std::string(type.ros_name);
  }
  return "(no ROS 2 type for " + dds_name + ")";
}

/// What a ROS 2 process learns of the formation's graph: `ros2 node list` reads the nodes from
/// ros_discovery_info and `ros2 topic info -v` the endpoints, with their type hashes, from the DCPS
/// builtin topics. One paced launch of the short scenario, stopped once every node is known.
TEST(DdsRuntime, EveryProcessIsARos2NodeWithItsEndpointsAndTypeHashes) {
  const Scratch dir_scratch("graph");
  Processes processes(test_domain(7));
  Participant participant(processes.domain());
  Reader<ParticipantEntitiesInfoMsg> discovery(participant, kDiscoveryInfoTopic, QosProfile::ros_discovery_info);
  const Entity participants(dds_create_reader(participant.get(), DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr),
                            "DCPSParticipant reader");
  const Entity publications(dds_create_reader(participant.get(), DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr),
                            "DCPSPublication reader");
  const Entity subscriptions(dds_create_reader(participant.get(), DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr),
                             "DCPSSubscription reader");
  processes.start("launch", {kFormation, "launch", kShortScenario, "--out", dir_scratch.path().string(), "--domain",
                             std::to_string(processes.domain()), "--rate", "4", "--no-report", "--run-id", "graph-7"});
  // After the type hash, the run's id, which ROS 2 does not read (rmw_dds_common's parse_key_value).
  const std::string run_user_data = std::string(kRunUserDataKey) + "=graph-7;";

  struct Node {
    std::string node_namespace;
    Gid participant;
    std::set<Gid> readers;
    std::set<Gid> writers;
  };
  const std::set<std::string> expected_nodes{"leader", "left", "right", "world"};  // short.yaml's robots
  std::map<std::string, Node> nodes;
  std::map<Gid, BuiltinEndpoint> writers;
  std::map<Gid, BuiltinEndpoint> readers;
  const auto complete = [&] {
    if (nodes.size() != expected_nodes.size()) return false;
    for (const auto& [name, node] : nodes) {
      for (const Gid& gid : node.writers)
        if (!writers.contains(gid)) return false;
      for (const Gid& gid : node.readers)
        if (!readers.contains(gid)) return false;
    }
    return true;
  };
  const Clock::time_point start = Clock::now();
  while (!complete() && std::chrono::duration<double>(Clock::now() - start).count() < 60.0) {
    discovery.take_each([&](const ParticipantEntitiesInfoMsg& msg) {
      for (std::uint32_t i = 0; i < msg.node_entities_info_seq._length; ++i) {
        const auto& info = msg.node_entities_info_seq._buffer[i];
        Node node{info.node_namespace, {}, {}, {}};
        std::memcpy(node.participant.data(), msg.gid.data, node.participant.size());
        for (std::uint32_t j = 0; j < info.reader_gid_seq._length; ++j) {
          Gid gid{};
          std::memcpy(gid.data(), info.reader_gid_seq._buffer[j].data, gid.size());
          node.readers.insert(gid);
        }
        for (std::uint32_t j = 0; j < info.writer_gid_seq._length; ++j) {
          Gid gid{};
          std::memcpy(gid.data(), info.writer_gid_seq._buffer[j].data, gid.size());
          node.writers.insert(gid);
        }
        nodes[info.node_name] = std::move(node);
      }
    });
    writers = read_endpoints(publications.get());
    readers = read_endpoints(subscriptions.get());
    processes.pump();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::map<Gid, std::string> enclaves;
  {
    void* samples[64] = {nullptr};
    dds_sample_info_t infos[64];
    const dds_return_t count = dds_read(participants.get(), samples, infos, 64, 64);
    for (dds_return_t i = 0; i < count; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* sample = static_cast<const dds_builtintopic_participant_t*>(samples[i]);
      enclaves[to_gid(sample->key)] = user_data_of(sample->qos);
    }
    if (count > 0) static_cast<void>(dds_return_loan(participants.get(), samples, count));
  }
  processes["launch"].send(SIGINT);
  ASSERT_TRUE(processes.wait("launch", 60.0).has_value()) << "launch did not stop";

  std::set<std::string> names;
  for (const auto& [name, node] : nodes) names.insert(name);
  ASSERT_EQ(names, expected_nodes) << "ros2 node list";
  for (const auto& [name, node] : nodes) {
    SCOPED_TRACE("node /" + name);
    EXPECT_EQ(node.node_namespace, "/");
    EXPECT_EQ(enclaves[node.participant], "enclave=/;") << "the participant's USER_DATA";
    // The node's endpoints are exactly its participant's, but for the ros_discovery_info writer (which
    // rmw does not count as a node's).
    std::set<Gid> own_writers;
    std::set<std::string> writer_topics;
    for (const auto& [gid, endpoint] : writers) {
      if (endpoint.participant != node.participant) continue;
      EXPECT_EQ(endpoint.user_data, "typehash=" + type_hash(ros_name_of(endpoint.type)) + ";" + run_user_data)
          << endpoint.topic;
      if (endpoint.topic == kDiscoveryInfoTopic) {
        EXPECT_EQ(endpoint.type, "rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_");
        EXPECT_EQ(endpoint.durability, DDS_DURABILITY_TRANSIENT_LOCAL);
        continue;
      }
      own_writers.insert(gid);
      writer_topics.insert(endpoint.topic);
    }
    std::set<Gid> own_readers;
    std::set<std::string> reader_topics;
    for (const auto& [gid, endpoint] : readers) {
      if (endpoint.participant != node.participant) continue;
      EXPECT_EQ(endpoint.user_data, "typehash=" + type_hash(ros_name_of(endpoint.type)) + ";" + run_user_data)
          << endpoint.topic;
      own_readers.insert(gid);
      reader_topics.insert(endpoint.topic);
    }
    EXPECT_EQ(node.writers, own_writers);
    EXPECT_EQ(node.readers, own_readers);
    if (name == "world") {
      EXPECT_TRUE(writer_topics.contains("rt/clock"));
      EXPECT_TRUE(reader_topics.contains("rt/left/cmd_vel"));
      EXPECT_EQ(own_writers.size(), 1 + 2 * 3U) << "clock, and each robot's joint_states and uwb/ranges";
      EXPECT_EQ(own_readers.size(), 3 * 3U) << "each robot's cmd_vel, odom and status";
    } else {
      EXPECT_TRUE(writer_topics.contains("rt/" + name + "/cmd_vel"));
      EXPECT_TRUE(reader_topics.contains("rt/" + name + "/joint_states"));
      EXPECT_TRUE(writer_topics.contains("rt/" + name + "/neighbor_state"));
      EXPECT_EQ(own_writers.size(), 5U) << "cmd_vel, odom, status, leader_state, neighbor_state";
      EXPECT_EQ(own_readers.size(), name == "leader" ? 4U : 5U)
          << "joint_states, uwb/ranges, the two other robots' neighbor_state (and the leader's state)";
    }
  }
}

/// `--network` takes loopback or host only, for `launch` and `node`, and says so before starting anything.
TEST(DdsRuntime, UnknownNetworkModeIsRefused) {
  Processes processes(test_domain(8));
  processes.start("launch", {kFormation, "launch", "--network", "lan", "--out", "unused"});
  processes.start("node", {kFormation, "node", "world", "--network", "lan"});
  for (const char* name : {"launch", "node"}) {
    const auto status = processes.wait(name, 30.0);
    ASSERT_TRUE(status.has_value()) << name;
    EXPECT_FALSE(status->success()) << name;
    EXPECT_NE(processes.output(name).find("--network: lan not in {loopback,host}"), std::string::npos)
        << processes.output(name);
  }
  EXPECT_FALSE(std::filesystem::exists("unused"));
}

/// `node follower` takes several robots as repeated --robot options or as one comma-separated list (both
/// seen here by the refusal of a robot named twice, which comes before any DDS entity exists), and
/// `launch` refuses --robots-per-process 0, and more than one robot to a process behind an emulated link.
TEST(DdsRuntime, NodeTakesSeveralRobotsEitherWay) {
  Processes processes(test_domain(14));
  processes.start("repeated", {kFormation, "node", "follower", "--robot", "left", "--robot", "left"});
  processes.start("listed", {kFormation, "node", "follower", "--robot", "right,left,right"});
  processes.start("launch", {kFormation, "launch", "--robots-per-process", "0", "--out", "unused-per-process"});
  processes.start("linked",
                  {kFormation, "launch", "--robots-per-process", "2", "--link", "loss=0.1", "--out", "unused-linked"});
  for (const auto& [name, robot] : {std::pair{"repeated", "left"}, std::pair{"listed", "right"}}) {
    const auto status = processes.wait(name, 30.0);
    ASSERT_TRUE(status.has_value()) << name;
    EXPECT_EQ(status->code, 1) << name;
    EXPECT_NE(
        processes.output(name).find(std::string("error: default scenario: --robot: \"") + robot + "\" is named twice"),
        std::string::npos)
        << processes.output(name);
  }
  const auto launch = processes.wait("launch", 30.0);
  ASSERT_TRUE(launch.has_value());
  EXPECT_FALSE(launch->success());
  EXPECT_NE(processes.output("launch").find("--robots-per-process: Value 0 not in range 1 to 256"), std::string::npos)
      << processes.output("launch");
  EXPECT_FALSE(std::filesystem::exists("unused-per-process"));
  const auto linked = processes.wait("linked", 30.0);
  ASSERT_TRUE(linked.has_value());
  EXPECT_FALSE(linked->success());
  EXPECT_NE(processes.output("linked").find("--link emulates the link of a process of one robot: it needs "
                                            "--robots-per-process 1, not 2"),
            std::string::npos)
      << processes.output("linked");
  EXPECT_FALSE(std::filesystem::exists("unused-linked"));
}

/// A formation with more robots than the configuration has participant indices is refused before
/// planning or starting a process: 111 robots and the world against the shipped 101 indices.
TEST(DdsRuntime, LaunchBeyondTheParticipantIndicesIsRefused) {
  const std::filesystem::path scenario = std::filesystem::temp_directory_path() / "formation-111-robots.yaml";
  std::ofstream(scenario) << "formation: {shape: line, count: 110}\n";
  Processes processes(test_domain(9));
  processes.start("launch", {kFormation, "launch", scenario.string(), "--out", "unused-111"});
  const auto status = processes.wait("launch", 30.0);
  ASSERT_TRUE(status.has_value());
  EXPECT_FALSE(status->success());
  const std::string output = processes.output("launch");
  EXPECT_NE(output.find(
                "error: launch: 112 processes (the world and 111 for the robots) need as many DDS participant indices"),
            std::string::npos)
      << output;
  EXPECT_EQ(output.find("robots and the world on DDS domain"), std::string::npos)
      << "processes were started: " << output;
  EXPECT_FALSE(std::filesystem::exists("unused-111"));
  std::filesystem::remove(scenario);
}

/// config/cyclonedds-loopback.xml leaves room for 32 processes and more on one host: 34 ddsperf
/// processes (one participant each, as every formation process) and this one all discover each other.
TEST(DdsRuntime, LoopbackConfigurationHoldsMoreThan32Processes) {
  const std::string ddsperf = FORMATION_DDSPERF;
  if (ddsperf.empty()) GTEST_SKIP() << "ddsperf (cyclonedds-tools) not installed";
  constexpr int kProcesses = 34;
  Processes processes(test_domain(6));
  for (int i = 0; i < kProcesses; ++i) {
    processes.start("ddsperf" + std::to_string(i),
                    {ddsperf, "-D", "90", "-i", std::to_string(processes.domain()), "sub"});
  }
  Participant participant(processes.domain());
  const dds_entity_t reader = dds_create_reader(participant.get(), DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr);
  ASSERT_GT(reader, 0);
  std::size_t seen = 0;
  const Clock::time_point start = Clock::now();
  while (std::chrono::duration<double>(Clock::now() - start).count() < 60.0) {
    void* samples[128] = {nullptr};
    dds_sample_info_t infos[128];
    const dds_return_t count = dds_read(reader, samples, infos, 128, 128);
    seen = 0;
    for (dds_return_t i = 0; i < count; ++i) seen += infos[i].instance_state == DDS_ALIVE_INSTANCE_STATE ? 1 : 0;
    if (count > 0) static_cast<void>(dds_return_loan(reader, samples, count));
    if (seen >= kProcesses + 1) break;
    processes.pump();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  EXPECT_EQ(seen, static_cast<std::size_t>(kProcesses + 1)) << "participants discovered, this one included";
  for (int i = 0; i < kProcesses; ++i) {
    EXPECT_TRUE(processes["ddsperf" + std::to_string(i)].running()) << "ddsperf " << i << " could not start";
  }
}

}  // namespace
}  // namespace formation::dds

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  setenv("CYCLONEDDS_URI", ("file://" + formation::dds::shipped_dds_config().string()).c_str(), 1);
  return RUN_ALL_TESTS();
}
