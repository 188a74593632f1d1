// The cross-vendor tests (docs/dds.md, "Networks"): the formation's processes against a stand-in for
// a ROS 2 node that has no configuration of its own.
//   - Fast DDS (dds/fastdds/ros2_peer.cpp, Debian's Fast DDS, types from fastddsgen) with the
//     participant settings of rmw_fastrtps: its defaults, Humble's ROS_LOCALHOST_ONLY=1 and Jazzy's
//     ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST;
//   - Cyclone DDS on its defaults (this process, CYCLONEDDS_URI unset), as rmw_cyclonedds uses it.
// Each case runs dds/tests/scenarios/interop.yaml as `formation node` processes (world, leader, left;
// the robot "right" has no node) on domain 0 with a --network mode, while the peer subscribes to
// rt/clock, rt/left/cmd_vel and rt/left/odom and publishes a constant Twist on rt/right/cmd_vel. Then
// every sample received is compared with robots.csv exactly, and right must have driven at that
// command. Every case runs in a network namespace of its own (in_netns.sh: lo and a LAN-like eth0
// leading nowhere), so multicast discovery is tried for real without reaching any network, and
// domain 0 is nobody else's. Two cases, with no peer, launch the formation there over multicast on lo
// and over Cyclone's shared memory (beside a RouDi of their own, with_roudi.sh) and compare it with
// `formation run`.

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "formation/dds/entities.hpp"
#include "formation/dds/launch.hpp"
#include "formation/dds/messages.hpp"
#include "formation/dds/process.hpp"
#include "formation/io/scenario_file.hpp"
#include "process_group.hpp"
#include "robots_csv.hpp"
#include "scratch.hpp"

namespace formation::dds {
namespace {

using Clock = std::chrono::steady_clock;

const std::string kFormation = FORMATION_EXECUTABLE;
const std::string kScenario = std::string(FORMATION_DDS_TEST_DIR) + "/scenarios/interop.yaml";
constexpr std::uint32_t kDomain = 0;  // ROS 2's default, in this test's own network namespace
// The Twist published on the node-less robot's cmd_vel, within its wheel limits.
constexpr double kRightV = 0.2;
constexpr double kRightOmega = 0.1;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

struct OdomSample {
  TimeMsg stamp{};
  std::string frame;
  std::string child;
  std::array<double, 3> position{};
  geometry_msgs_msg_dds__Quaternion_ orientation{};
  std::array<double, 6> twist{};
};

/// What the peer received and sent.
struct Received {
  std::vector<TimeMsg> clock;
  std::vector<std::array<double, 6>> cmd_vel;
  std::vector<OdomSample> odom;
  std::size_t sent{0};
};

/// The Fast DDS peer's output (its header comment gives the lines).
Received parse_peer_output(const std::string& text) {
  Received received;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    std::istringstream fields(line);
    std::string kind;
    fields >> kind;
    const auto next = [&fields] {
      std::string word;
      fields >> word;
      return std::strtod(word.c_str(), nullptr);  // hexadecimal floating point, exact
    };
    if (kind == "clock") {
      TimeMsg t{};
      fields >> t.sec >> t.nanosec;
      received.clock.push_back(t);
    } else if (kind == "cmd_vel") {
      std::array<double, 6> twist{};
      for (double& value : twist) value = next();
      received.cmd_vel.push_back(twist);
    } else if (kind == "odom") {
      OdomSample odom;
      fields >> odom.stamp.sec >> odom.stamp.nanosec >> odom.frame >> odom.child;
      for (double& value : odom.position) value = next();
      odom.orientation.x = next();
      odom.orientation.y = next();
      odom.orientation.z = next();
      odom.orientation.w = next();
      for (double& value : odom.twist) value = next();
      received.odom.push_back(odom);
    } else if (kind == "sent") {
      fields >> received.sent;
    }
  }
  return received;
}

using formation::dds::test::ProcessGroup;
using formation::dds::test::read_robots_csv;
using formation::dds::test::Scratch;

double num(const std::map<std::string, std::string>& row, const std::string& column) {
  return std::stod(row.at(column));
}

/// The formation's processes of one case, their outputs kept and shown when the case fails.
class Formation : public ProcessGroup {
 public:
  explicit Formation(std::string network)
      : network_(std::move(network)),
        dir_(::testing::UnitTest::GetInstance()->current_test_info()->name(), "formation-interop") {}
  // The processes end before their output folder is removed.
  ~Formation() { stop_all(); }
  Formation(const Formation&) = delete;
  Formation& operator=(const Formation&) = delete;

  /// `formation node ROLE ... --network <mode> --rate 2`; CYCLONEDDS_URI is emptied so that --network
  /// applies. Every process paced, as `formation launch` starts them, so that a later match on a loaded
  /// machine misses only the first steps.
  void node(const std::string& name, std::vector<std::string> args) {
    args.insert(args.begin(), {kFormation, "node"});
    args.insert(args.end(), {kScenario, "--domain", std::to_string(kDomain), "--network", network_, "--rate", "2"});
    start(name, args, {"CYCLONEDDS_URI="});
  }
  [[nodiscard]] const std::filesystem::path& dir() const { return dir_.path(); }

  /// The world, after the peer has matched left's writers. While it waits for the node-less robot
  /// (--start-timeout) the formation's side matches the peer's readers: measured up to 5.5 s after
  /// the peer matched, with Fast DDS on the Humble localhost-only settings.
  void start_world() { node("world", {"world", "--out", dir_.path().string(), "--no-report", "--start-timeout", "8"}); }

  /// Waits for the world and the two nodes to complete the run.
  void finish() {
    const auto world = wait("world", 120.0);
    ASSERT_TRUE(world && world->success()) << "world: " << (world ? world->describe() : "still running");
    for (const char* name : {"leader", "left"}) {
      const auto status = wait(name, 30.0);
      EXPECT_TRUE(status && status->success()) << name;
    }
  }

 private:
  std::string network_;
  Scratch dir_;  ///< the world's output folder
};

/// Every received sample against robots.csv, and the node-less robot against the Twist sent to it.
void check_against_run(const Received& received, const std::filesystem::path& dir) {
  const Scenario scenario = io::load_scenario(kScenario);
  const auto rows = read_robots_csv(dir / "robots.csv");
  const auto& left = rows.at("left");
  const auto& right = rows.at("right");
  const std::size_t steps = left.size();
  const double dt = scenario.sim.dt;
  std::cout << "received " << received.clock.size() << " /clock, " << received.cmd_vel.size() << " cmd_vel, "
            << received.odom.size() << " odom of " << steps << " steps; sent " << received.sent << " Twists\n";

  // /clock (best effort, keep last 1: some may be lost): each a step of the run, in order.
  ASSERT_FALSE(received.clock.empty());
  double previous = -1.0;
  for (const TimeMsg& stamp : received.clock) {
    const std::optional<double> t = from_ros_time(stamp);
    ASSERT_TRUE(t.has_value());
    const auto k = static_cast<std::size_t>(std::lround(*t / dt));
    ASSERT_LT(k, steps) << *t;
    EXPECT_EQ(to_ros_time(num(left[k], "t")).sec, stamp.sec) << *t;
    EXPECT_EQ(to_ros_time(num(left[k], "t")).nanosec, stamp.nanosec) << *t;
    EXPECT_GT(*t, previous);
    previous = *t;
  }

  // odom (reliable): the pose estimate the world recorded at the step of the stamp, bit for bit. In real
  // time an answer that comes after its step is due is recorded at a later step: at least half the steps'
  // are on time (measured: all or all but a few).
  ASSERT_GE(received.odom.size(), steps / 2) << "too few odom samples: the writer matched late";
  std::size_t on_time = 0;
  for (const OdomSample& odom : received.odom) {
    const std::optional<double> t = from_ros_time(odom.stamp);
    ASSERT_TRUE(t.has_value());
    const auto k = static_cast<std::size_t>(std::lround(*t / dt));
    ASSERT_LT(k, steps);
    EXPECT_EQ(to_ros_time(num(left[k], "t")).nanosec, odom.stamp.nanosec);
    EXPECT_EQ(odom.frame, "map");
    EXPECT_EQ(odom.child, "left/base_link");
    EXPECT_EQ(odom.position[2], 0.0);
    for (const double value : odom.twist) EXPECT_TRUE(std::isfinite(value));
    on_time += odom.position[0] == num(left[k], "x_est") && odom.position[1] == num(left[k], "y_est") &&
                       quaternion_to_yaw(odom.orientation) == num(left[k], "heading_est")
                   ? 1
                   : 0;
  }
  std::cout << on_time << " odom samples recorded at their stamp\n";
  EXPECT_GE(on_time, steps / 2) << "odom samples equal to the estimate robots.csv records at their stamp";

  // cmd_vel (reliable, no stamp): in order, commands the world applied, bit for bit (the first ones may
  // be missed while the writer matches the reader; in real time a late one is superseded by the next step's
  // before it is applied): at least half the steps' are found, each after the one found before it.
  ASSERT_GE(received.cmd_vel.size(), steps / 2) << "too few cmd_vel samples: the writer matched late";
  std::size_t row = 0;
  std::size_t applied = 0;
  for (const auto& twist : received.cmd_vel) {
    EXPECT_EQ(twist[1], 0.0);
    EXPECT_EQ(twist[2], 0.0);
    EXPECT_EQ(twist[3], 0.0);
    EXPECT_EQ(twist[4], 0.0);
    std::size_t found = row;
    while (found < steps && (twist[0] != num(left[found], "v_cmd") || twist[5] != num(left[found], "omega_cmd"))) {
      ++found;
    }
    if (found == steps) continue;
    ++applied;
    row = found + 1;
  }
  EXPECT_GE(applied, steps / 2) << "cmd_vel samples found, in order, among the commands robots.csv applied";
  bool moving = false;
  for (const auto& twist : received.cmd_vel) moving = moving || twist[0] != 0.0;
  EXPECT_TRUE(moving) << "only zero commands: nothing was compared";

  // The node-less robot drove at the Twist it was sent: the world applied exactly that command and
  // the robot reached its speed.
  ASSERT_GT(received.sent, 0U);
  std::size_t obeyed = 0;
  for (const auto& row : right) obeyed += num(row, "v_cmd") == kRightV && num(row, "omega_cmd") == kRightOmega ? 1 : 0;
  EXPECT_GE(obeyed, steps / 2) << "steps at which right's applied command is the Twist sent";
  EXPECT_EQ(num(right.back(), "v_cmd"), kRightV);
  EXPECT_EQ(num(right.back(), "omega_cmd"), kRightOmega);
  EXPECT_NEAR(num(right.back(), "v"), kRightV, 0.01);
  EXPECT_NEAR(num(right.back(), "omega"), kRightOmega, 0.01);
}

#ifdef FORMATION_FASTDDS_PEER
const std::string kFastDdsPeer = FORMATION_FASTDDS_PEER;

/// A Fast DDS peer with rmw_fastrtps's settings for `transport`, the formation with `network`.
void run_with_fastdds(const std::string& transport, const std::string& network) {
  Formation run(network);
  // The peer first, as a ROS 2 node already running; FASTRTPS_DEFAULT_PROFILES_FILE emptied so that no
  // XML profile changes its defaults.
  run.start("peer",
            {kFastDdsPeer, "--domain", std::to_string(kDomain), "--transport", transport, "--listen", "left",
             "--command", "right", "--v", std::to_string(kRightV), "--omega", std::to_string(kRightOmega), "--seconds",
             "90", "--quiet", "2"},
            {"FASTRTPS_DEFAULT_PROFILES_FILE="});
  run.node("leader", {"leader"});
  run.node("left", {"follower", "--robot", "left"});
  const Clock::time_point start = Clock::now();
  while (run.output("peer").find("ready") == std::string::npos && seconds_since(start) < 30.0) {
    run.pump();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_NE(run.output("peer").find("ready"), std::string::npos) << "the Fast DDS peer matched no writer of left";
  run.start_world();
  run.finish();
  const auto peer = run.wait("peer", 60.0);
  ASSERT_TRUE(peer && peer->success()) << "peer: " << (peer ? peer->describe() : "still running");
  check_against_run(parse_peer_output(run.output("peer")), run.dir());
}

TEST(DdsInterop, FastDdsDefaultsMatchOnLoopback) { run_with_fastdds("default", "loopback"); }
TEST(DdsInterop, FastDdsHumbleLocalhostOnlyMatchesOnLoopback) { run_with_fastdds("localhost-only", "loopback"); }
TEST(DdsInterop, FastDdsJazzyLocalhostRangeMatchesOnLoopback) { run_with_fastdds("localhost-range", "loopback"); }
TEST(DdsInterop, FastDdsDefaultsMatchOnHost) { run_with_fastdds("default", "host"); }
TEST(DdsInterop, FastDdsHumbleLocalhostOnlyMatchesOnHost) { run_with_fastdds("localhost-only", "host"); }
TEST(DdsInterop, FastDdsJazzyLocalhostRangeMatchesOnHost) { run_with_fastdds("localhost-range", "host"); }
#endif

/// Cyclone DDS on its defaults in this process (main unsets CYCLONEDDS_URI), the formation on `host`.
TEST(DdsInterop, CycloneDefaultsMatchOnHost) {
  ASSERT_EQ(std::getenv("CYCLONEDDS_URI"), nullptr);
  Formation run("host");
  Participant participant(kDomain);
  Reader<ClockMsg> clock(participant, std::string(kClockTopic), QosProfile::ros_clock);
  Reader<TwistMsg> cmd(participant, topic_name("left", RobotTopic::cmd_vel), QosProfile::ros_default);
  Reader<OdometryMsg> odom(participant, topic_name("left", RobotTopic::odom), QosProfile::ros_default);
  Writer<TwistMsg> command(participant, topic_name("right", RobotTopic::cmd_vel), QosProfile::ros_default);
  WaitSet waitset(participant);
  for (const dds_entity_t condition : {clock.condition(), cmd.condition(), odom.condition()}) waitset.attach(condition);
  run.node("leader", {"leader"});
  run.node("left", {"follower", "--robot", "left"});
  const Clock::time_point start = Clock::now();
  while ((cmd.matched() == 0 || odom.matched() == 0) && seconds_since(start) < 30.0) {
    run.pump();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_GT(cmd.matched(), 0U) << "Cyclone DDS on its defaults matched no writer of left";
  ASSERT_GT(odom.matched(), 0U);
  run.start_world();

  Received received;
  const TwistMsg twist = make_twist({kRightV, kRightOmega});
  const auto take = [&] {
    clock.take_each([&](const ClockMsg& msg) {
      received.clock.push_back(msg.clock);
      received.sent += command.write(twist) ? 1 : 0;
    });
    cmd.take_each([&](const TwistMsg& msg) {
      received.cmd_vel.push_back(
          {msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y, msg.angular.z});
    });
    odom.take_each([&](const OdometryMsg& msg) {
      const auto& p = msg.pose.pose.position;
      const auto& v = msg.twist.twist;
      received.odom.push_back({msg.header.stamp,
                               msg.header.frame_id,
                               msg.child_frame_id,
                               {p.x, p.y, p.z},
                               msg.pose.pose.orientation,
                               {v.linear.x, v.linear.y, v.linear.z, v.angular.x, v.angular.y, v.angular.z}});
    });
  };
  std::optional<ExitStatus> world;
  const Clock::time_point begin = Clock::now();
  while (!world && seconds_since(begin) < 120.0) {
    take();
    run.pump();
    static_cast<void>(waitset.wait(0.01));
    world = run.poll("world");
  }
  take();  // what arrived with the last step
  ASSERT_TRUE(world && world->success()) << "world: " << (world ? world->describe() : "still running");
  run.finish();
  check_against_run(received, run.dir());
}

// Runs `formation run` of `scenario` into `simulated` and checks every row's position in the launch's
// robots.csv (in `launched`) against it. Called last: its ASSERTs end only this function.
void expect_run_matches_launch(Formation& run, const std::filesystem::path& launched,
                               const std::filesystem::path& simulated, const std::string& scenario = kScenario) {
  run.start("run", {kFormation, "run", scenario, "--out", simulated.string(), "--no-report"}, {});
  const auto simulator = run.wait("run", 60.0);
  ASSERT_TRUE(simulator && simulator->success()) << "run: " << (simulator ? simulator->describe() : "still running");
  const auto a = read_robots_csv(launched / "robots.csv");
  const auto b = read_robots_csv(simulated / "robots.csv");
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [robot, rows] : b) {
    ASSERT_EQ(a.at(robot).size(), rows.size()) << robot;
    for (std::size_t k = 0; k < rows.size(); ++k) {
      // The last digits of the rad/s <-> m/s and yaw <-> quaternion conversions ("Lock-step simulation time").
      ASSERT_NEAR(num(a.at(robot)[k], "x"), num(rows[k], "x"), 1e-8) << robot << " row " << k;
      ASSERT_NEAR(num(a.at(robot)[k], "y"), num(rows[k], "y"), 1e-8) << robot << " row " << k;
    }
  }
}

/// Multicast on loopback (docs/dds.md, "Multicast on loopback"): with lo's multicast flag on in this
/// namespace and Cyclone allowed to multicast, the states several processes read go to 239.255.0.1 once
/// (seen here as packets at the domain's multicast data port), and a lock-step `formation launch`
/// still reproduces `formation run`.
TEST(DdsInterop, LockStepOverMulticastLoopbackMatchesTheSimulator) {
  ASSERT_EQ(std::system("ip link set lo multicast on"), 0);
  struct LoMulticastOff {
    ~LoMulticastOff() { static_cast<void>(std::system("ip link set lo multicast off")); }
  } restore;
  // A listener at the data port of domain 0's default multicast address (7400 + 1), as Cyclone binds it.
  const int socket_fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(socket_fd, 0);
  const int one = 1;
  ASSERT_EQ(::setsockopt(socket_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one), 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(7401);
  address.sin_addr.s_addr = htonl(INADDR_ANY);
  ASSERT_EQ(::bind(socket_fd, reinterpret_cast<const sockaddr*>(&address), sizeof address), 0);
  ip_mreq group{};
  ASSERT_EQ(::inet_pton(AF_INET, "239.255.0.1", &group.imr_multiaddr), 1);
  group.imr_interface.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::setsockopt(socket_fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &group, sizeof group), 0);
  const timeval receive_timeout{0, 20000};
  ASSERT_EQ(::setsockopt(socket_fd, SOL_SOCKET, SO_RCVTIMEO, &receive_timeout, sizeof receive_timeout), 0);

  Formation run("loopback");
  const std::filesystem::path launched = run.dir() / "launch";
  const std::filesystem::path simulated = run.dir() / "run";
  run.start(
      "launch",
      {kFormation, "launch", kScenario, "--out", launched.string(), "--no-report", "--domain", std::to_string(kDomain)},
      {"CYCLONEDDS_URI=file://" + shipped_dds_config().string() +
       ",<General><AllowMulticast>true</AllowMulticast></General>"});
  std::size_t packets = 0;
  std::array<char, 65536> buffer{};
  std::optional<ExitStatus> launch;
  const Clock::time_point begin = Clock::now();
  while (!launch && seconds_since(begin) < 120.0) {
    packets += ::recv(socket_fd, buffer.data(), buffer.size(), 0) > 0 ? 1 : 0;
    run.pump();
    launch = run.poll("launch");
  }
  ::close(socket_fd);
  ASSERT_TRUE(launch && launch->success()) << "launch: " << (launch ? launch->describe() : "still running");
  std::cout << packets << " packets at 239.255.0.1:7401 during the launch\n";
  EXPECT_GT(packets, 0U) << "the states read by several processes went out by multicast";

  expect_run_matches_launch(run, launched, simulated);
}

/// Several followers in one process (docs/dds.md, "Several robots in one process"): `launch
/// --robots-per-process 2` runs left and right in one process on one participant, which announces both
/// as ROS 2 nodes on ros_discovery_info, each with readers and writers of its own, as a component
/// container does; the lock-step run still reproduces `formation run`.
TEST(DdsInterop, FollowersSharingAProcessMatchTheSimulator) {
  Formation run("loopback");
  const std::filesystem::path launched = run.dir() / "launch";
  const std::filesystem::path simulated = run.dir() / "run";
  // Of no run, so that it hears the launch's announcements; on the launch's configuration, so that they meet.
  ASSERT_EQ(setenv("CYCLONEDDS_URI", ("file://" + shipped_dds_config().string()).c_str(), 1), 0);
  Participant participant(kDomain);
  Reader<ParticipantEntitiesInfoMsg> discovery(participant, kDiscoveryInfoTopic, QosProfile::ros_discovery_info);
  run.start("launch",
            {kFormation, "launch", kScenario, "--out", launched.string(), "--no-report", "--domain",
             std::to_string(kDomain), "--robots-per-process", "2"},
            {});
  struct Node {
    Gid participant{};
    std::set<Gid> endpoints;
  };
  std::map<std::string, Node> nodes;
  std::optional<ExitStatus> launch;
  const Clock::time_point begin = Clock::now();
  while (!launch && seconds_since(begin) < 120.0) {
    discovery.take_each([&](const ParticipantEntitiesInfoMsg& msg) {
      for (std::uint32_t i = 0; i < msg.node_entities_info_seq._length; ++i) {
        const auto& info = msg.node_entities_info_seq._buffer[i];
        Node node;
        std::memcpy(node.participant.data(), msg.gid.data, node.participant.size());
        for (const auto* seq : {&info.reader_gid_seq, &info.writer_gid_seq}) {
          for (std::uint32_t j = 0; j < seq->_length; ++j) {
            Gid gid{};
            std::memcpy(gid.data(), seq->_buffer[j].data, gid.size());
            node.endpoints.insert(gid);
          }
        }
        nodes[info.node_name] = std::move(node);
      }
    });
    run.pump();
    launch = run.poll("launch");
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(launch && launch->success()) << "launch: " << (launch ? launch->describe() : "still running");
  ASSERT_EQ(nodes.size(), 4U) << "ros2 node list: leader, left, right, world";
  for (const char* name : {"leader", "left", "right", "world"}) ASSERT_TRUE(nodes.contains(name)) << name;
  EXPECT_EQ(nodes["left"].participant, nodes["right"].participant) << "one process, one participant";
  EXPECT_NE(nodes["left"].participant, nodes["leader"].participant);
  EXPECT_NE(nodes["left"].participant, nodes["world"].participant);
  // Each its encoders, ranges, parent state and the other robots' states; its five writers.
  EXPECT_GE(nodes["left"].endpoints.size(), 9U);
  EXPECT_EQ(nodes["left"].endpoints.size(), nodes["right"].endpoints.size());
  for (const Gid& gid : nodes["left"].endpoints) EXPECT_FALSE(nodes["right"].endpoints.contains(gid));

  expect_run_matches_launch(run, launched, simulated);
}

/// A chain in one process (examples/tree_column.yaml's second, third and fourth, each following the one
/// before, its first 4 s): each child hears its parent's state on their shared participant, delivered on
/// the parent's thread, and the lock-step run still reproduces `formation run`.
TEST(DdsInterop, AChainInOneProcessMatchesTheSimulator) {
  Formation run("loopback");
  const std::filesystem::path scenario = run.dir() / "chain.yaml";
  {
    std::ifstream example(std::string(FORMATION_EXAMPLES_DIR) + "/tree_column.yaml");
    std::ofstream out(scenario);
    out << example.rdbuf() << "\nsim:\n  duration: 4.0\n";
  }
  const std::filesystem::path launched = run.dir() / "launch";
  run.start("launch",
            {kFormation, "launch", scenario.string(), "--out", launched.string(), "--no-report", "--domain",
             std::to_string(kDomain), "--robots-per-process", "3"},
            {});
  const auto launch = run.wait("launch", 120.0);
  ASSERT_TRUE(launch && launch->success()) << "launch: " << (launch ? launch->describe() : "still running");
  EXPECT_NE(run.output("launch").find("launch: started followers-1"), std::string::npos);
  EXPECT_EQ(run.output("launch").find("launch: started followers-2"), std::string::npos) << "all three in one";
  expect_run_matches_launch(run, launched, run.dir() / "run", scenario.string());
}

/// The processes' Cyclone traces of category shm: the iceoryx publishers and subscribers they made.
std::size_t count_in_traces(const std::filesystem::path& dir, const std::string& needle, std::size_t& files) {
  std::size_t count = 0;
  files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().filename().string().rfind("cyclone-", 0) != 0) continue;
    ++files;
    std::ifstream in(entry.path());
    for (std::string line; std::getline(in, line);) count += line.find(needle) != std::string::npos ? 1 : 0;
  }
  return count;
}

TEST(DdsInterop, LockStepOverSharedMemoryMatchesTheSimulator) {
  Formation run("loopback");
  const std::filesystem::path launched = run.dir() / "launch";
  const std::filesystem::path simulated = run.dir() / "run";
  const std::filesystem::path traces = run.dir() / "traces";
  std::filesystem::create_directories(traces);
  const std::filesystem::path shm_config = shipped_dds_config().parent_path() / "cyclonedds-shm.xml";
  run.start("launch",
            {kFormation, "launch", kScenario, "--out", launched.string(), "--no-report", "--domain",
             std::to_string(kDomain)},
            {"FORMATION_DDS_SHARED_MEMORY=1",
             "CYCLONEDDS_URI=file://" + shipped_dds_config().string() + ",file://" + shm_config.string() +
                 ",<Tracing><Category>shm</Category><OutputFile>" + traces.string() +
                 "/cyclone-${CYCLONEDDS_PID}.log</OutputFile></Tracing>"});
  const auto launch = run.wait("launch", 120.0);
  ASSERT_TRUE(launch && launch->success()) << "launch: " << (launch ? launch->describe() : "still running");
  std::size_t files = 0;
  // Cyclone logs these when a reader or writer gets an iceoryx subscriber or publisher.
  const std::size_t readers = count_in_traces(traces, "Reader's topic name will be DDS:Cyclone:rt/", files);
  const std::size_t writers = count_in_traces(traces, "Writer's topic name will be DDS:Cyclone:rt/", files);
  const std::size_t commands = count_in_traces(traces, "Reader's topic name will be DDS:Cyclone:rt/left/cmd_vel", files);
  std::cout << files << " processes' traces: " << readers << " readers and " << writers
            << " writers over shared memory\n";
  EXPECT_EQ(files, 4U) << "the world and the three nodes";
  EXPECT_EQ(commands, 1U) << "the world's reader of left's commands";
  EXPECT_GE(readers, 9U) << "at least each node's encoders, ranges and the world's commands, odometry, status";
  EXPECT_GE(writers, 9U);

  expect_run_matches_launch(run, launched, simulated);
}

}  // namespace
}  // namespace formation::dds

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  // Multicast discovery on domain 0 belongs in the namespace of in_netns.sh, not on a real network.
  if (std::getenv("FORMATION_IN_NETNS") == nullptr) {
    std::cerr << "test_dds_interop: run it through dds/tests/in_netns.sh (ctest does)\n";
    return 77;
  }
  unsetenv("CYCLONEDDS_URI");  // the Cyclone peer is on Cyclone's defaults
  return RUN_ALL_TESTS();
}
