// Latency from a leader's state to its followers' commands over Cyclone DDS (docs/dds.md, point 6).
// Not a test. This program plays the world and the leader in one process and starts N followers
// (`formation node follower`, in lock step, the safety filter off) on loopback, one process each or, with
// --processes K, K processes of several followers each (docs/dds.md, "Several robots in one process"). At every step (50 Hz by default) it publishes
// each follower's encoders and UWB ranges, lets the followers block on their leader's state, then
// publishes the leader's state and times the arrival of each follower's cmd_vel (on Cyclone's receive
// thread, a listener, as ddsperf times its round trips). Prints the median,
// p90, p99 and max over all (step, follower) pairs, and the same for the last follower of each step.
//
//   bench_dds_latency [--followers 2,20] [--processes K] [--rate 50] [--seconds 20] [--formation PATH]
// bench/dds_latency.sh runs it beside ddsperf's ping-pong on the same machine.

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "formation/control/reference_source.hpp"
#include "formation/control/robot_agent.hpp"
#include "formation/dds/entities.hpp"
#include "formation/dds/launch.hpp"
#include "formation/dds/messages.hpp"
#include "formation/dds/process.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/plan_reference.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/simulator.hpp"
#include "formation/sim/world.hpp"

namespace {

using namespace formation;
using namespace formation::dds;
using Clock = std::chrono::steady_clock;

double microseconds(Clock::duration d) { return std::chrono::duration<double, std::micro>(d).count(); }

/// The step's answers still to come; the last one to arrive wakes the main thread.
struct Pending {
  std::atomic<std::size_t> count{0};
  GuardCondition* all_arrived{nullptr};
};

/// A follower's cmd_vel as its reader's listener sees it.
struct Arrival {
  std::atomic<Clock::rep> at{0};  ///< the first arrival since reset, in Clock ticks; 0: none yet
  Pending* pending{nullptr};
};

/// A cmd_vel reader's listener: notes the first arrival of the step, and wakes the main thread only
/// when it is the step's last answer: on two cores, a wake-up of it per answer would take processor
/// time from the followers still to answer.
void note_arrival(dds_entity_t /*reader*/, void* arg) {
  auto* arrival = static_cast<Arrival*>(arg);
  Clock::rep none = 0;
  if (!arrival->at.compare_exchange_strong(none, Clock::now().time_since_epoch().count())) return;
  if (arrival->pending->count.fetch_sub(1) == 1) arrival->pending->all_arrived->trigger();
}

struct Stats {
  double median{0.0}, p90{0.0}, p99{0.0}, max{0.0};
  std::size_t count{0};
};

Stats stats_of(std::vector<double> samples) {
  Stats stats;
  if (samples.empty()) return stats;
  std::sort(samples.begin(), samples.end());
  const auto at = [&](double q) {
    return samples[std::min(samples.size() - 1, static_cast<std::size_t>(q * static_cast<double>(samples.size())))];
  };
  stats.median = at(0.5);
  stats.p90 = at(0.9);
  stats.p99 = at(0.99);
  stats.max = samples.back();
  stats.count = samples.size();
  return stats;
}

// No safety filter: in lock step a follower's filter waits for every other robot's state of the step
// before, which this world, paced whatever the answers, does not wait for; the followers would wait on
// each other, not on their leader's state.
std::string scenario_yaml(int followers, double rate) {
  std::ostringstream out;
  out << "# bench_dds_latency: a straight run, `followers` abreast, every step a ranging step, no safety filter.\n"
      << "leader:\n  start: {x: 0.0, y: 20.0, heading_deg: 0.0}\n  goal: {x: 100.0, y: 20.0, heading_deg: 0.0}\n"
      << "formation:\n  shape: line\n  count: " << followers << "\n  spacing: 2.0\n"
      << "sim:\n  dt: " << 1.0 / rate << "\n"
      << "uwb:\n  rate: " << rate << "\n"
      << "safety:\n  enabled: false\n";
  return out.str();
}

struct FollowerLink {
  std::string name;
  Writer<JointStateMsg> joints;
  Writer<UwbRangesMsg> uwb;
  Reader<TwistMsg> cmd;
  Reader<OdometryMsg> odom;
  Reader<RobotStatusMsg> status;
  JointStateBuffer joint_buffer;
  UwbRangesBuffer uwb_buffer;
  VelocityCommand command;
  bool ready{false};
};

/// The followers' names split into `processes` runs of consecutive ones, as even as they go (0: one each).
std::vector<std::string> follower_groups(const std::vector<std::string>& followers, std::size_t processes) {
  const std::size_t k = processes == 0 ? followers.size() : std::min(processes, followers.size());
  std::vector<std::string> groups(k);
  for (std::size_t i = 0; i < followers.size(); ++i) {
    std::string& group = groups[i * k / followers.size()];
    group += (group.empty() ? "" : ",") + followers[i];
  }
  return groups;
}

/// One measurement with `count` followers in `processes` processes (0: one each); returns false when the
/// followers did not come up.
bool measure(int count, std::size_t processes, double rate, double seconds, const std::string& executable,
             std::uint32_t domain) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("formation-bench-" + std::to_string(getpid()) + "-" + std::to_string(count));
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "scenario.yaml";
  std::ofstream(file) << scenario_yaml(count, rate);
  const Scenario scenario = io::load_scenario(file);
  const Plan plan = plan_scenario(scenario);
  const std::vector<Pose2> starts = initial_poses(plan);
  std::vector<std::string> names;
  for (const RobotPlan& robot : plan.robots) names.push_back(robot.name);
  World world(scenario, names, starts);
  const PlanReference leader_reference(plan, 0);  // outlives the agent
  RobotAgent leader(scenario.agent(), names[0], leader_reference, starts[0]);

  Participant participant(domain);
  Writer<FrameBroadcastMsg> state_out(participant, topic_name(names[0], RobotTopic::frame_broadcast),
                                      QosProfile::ros_default);
  // Both outlive the readers whose listeners write them.
  GuardCondition all_arrived(participant);
  Pending pending;
  pending.all_arrived = &all_arrived;
  std::vector<Arrival> arrivals(names.size() - 1);
  for (Arrival& arrival : arrivals) arrival.pending = &pending;
  std::vector<FollowerLink> links;
  links.reserve(names.size() - 1);
  for (std::size_t i = 1; i < names.size(); ++i) {
    const std::string& name = names[i];
    links.push_back({name,
                     {participant, topic_name(name, RobotTopic::joint_states), QosProfile::ros_default},
                     {participant, topic_name(name, RobotTopic::uwb_ranges), QosProfile::ros_default},
                     // The world's readers' QoS (docs/dds.md, "QoS per topic").
                     {participant, topic_name(name, RobotTopic::cmd_vel), QosProfile::latest_state},
                     {participant, topic_name(name, RobotTopic::odom), QosProfile::latest_state},
                     {participant, topic_name(name, RobotTopic::status), QosProfile::latest_state},
                     {},
                     {},
                     {},
                     false});
  }
  for (std::size_t j = 0; j < links.size(); ++j) links[j].cmd.on_data_available(&note_arrival, &arrivals[j]);
  WaitSet waitset(participant);  // until every follower is ready
  for (const FollowerLink& link : links) {
    waitset.attach(link.cmd.condition());
    waitset.attach(link.status.condition());
  }
  WaitSet answers(participant);  // a step's answers: only the last one's arrival wakes this thread
  answers.attach(all_arrived.get());

  std::vector<std::string> env;
  if (std::getenv("CYCLONEDDS_URI") == nullptr) env.push_back("CYCLONEDDS_URI=file://" + shipped_dds_config().string());
  std::vector<ChildProcess> children;
  for (const std::string& robots : follower_groups({names.begin() + 1, names.end()}, processes)) {
    children.emplace_back(std::vector<std::string>{executable, "node", "follower", file.string(), "--robot", robots,
                                                   "--domain", std::to_string(domain)},
                          ChildProcess::Options{env, true, true});
  }
  const auto drain_output = [&] {
    for (ChildProcess& child : children) static_cast<void>(child.read_output());
  };

  // Every follower READY.
  const Clock::time_point start = Clock::now();
  for (;;) {
    drain_output();
    std::size_t ready = 0;
    for (FollowerLink& link : links) {
      link.status.take_each([&](const RobotStatusMsg& msg) { link.ready = link.ready || msg.status == kStatusReady; });
      link.cmd.take_each([](const TwistMsg&) {});
      link.odom.take_each([](const OdometryMsg&) {});
      ready += link.ready ? 1 : 0;
    }
    if (ready == links.size() && state_out.matched() >= links.size()) break;
    if (std::chrono::duration<double>(Clock::now() - start).count() > 120.0) {
      std::cerr << "bench: only " << ready << " of " << links.size() << " followers ready after 120 s\n";
      return false;
    }
    static_cast<void>(waitset.wait(0.05));
  }

  const double dt = scenario.sim.dt;
  const auto steps = static_cast<std::size_t>(seconds * rate);
  const std::size_t warmup = static_cast<std::size_t>(rate);  // the first second
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
  const auto settle = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(0.25 / rate));
  // Allocated before the timed loop, so that no reallocation lands between a state and its answers.
  std::vector<double> each;
  std::vector<double> last;
  std::vector<double> writes;  // the leader's state write: Cyclone's sends to every reader (or one multicast)
  each.reserve(steps * links.size());
  last.reserve(steps);
  writes.reserve(steps);
  std::vector<bool> answered(links.size());
  std::size_t missing = 0;
  const Clock::time_point begin = Clock::now();
  for (std::size_t k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * dt;
    std::this_thread::sleep_until(begin + k * period);
    drain_output();
    // The world: encoders and ranges of every robot; the leader's own software consumes its share.
    for (std::size_t i = 0; i < names.size(); ++i) {
      const WheelSpeeds wheels = k > 0 ? world.odometry(i) : world.body(i).wheels;
      const std::vector<RangeMeasurement> ranges = world.ranges(i, t);
      if (i == 0) {
        if (k > 0) leader.on_odometry(wheels, dt);
        static_cast<void>(leader.on_ranges(ranges));
        continue;
      }
      FollowerLink& link = links[i - 1];
      static_cast<void>(
          link.joints.write(make_joint_state(t, wheels, scenario.motor.nominal.wheel_radius, link.joint_buffer)));
      static_cast<void>(link.uwb.write(make_uwb_ranges(t, link.name, ranges, link.uwb_buffer)));
    }
    const AgentOutput output = leader.act(t);
    const FrameBroadcastMsg state = make_frame_broadcast(leader.broadcast(t));
    // The followers now wait for the leader's state; time it from its publication to their commands.
    std::this_thread::sleep_until(begin + k * period + settle);
    for (FollowerLink& link : links)
      link.cmd.take_each([&](const TwistMsg& msg) { link.command = {msg.linear.x, msg.angular.z}; });
    all_arrived.reset();
    pending.count = links.size();
    for (Arrival& arrival : arrivals) arrival.at = 0;
    const Clock::time_point sent = Clock::now();
    static_cast<void>(state_out.write(state));
    if (k >= warmup) writes.push_back(microseconds(Clock::now() - sent));
    const Clock::time_point deadline = begin + (k + 1) * period - settle / 4;
    while (pending.count.load() > 0 && Clock::now() < deadline) {
      static_cast<void>(answers.wait(std::chrono::duration<double>(deadline - Clock::now()).count()));
    }
    // The answers, taken once they are all in (or the step is over).
    std::fill(answered.begin(), answered.end(), false);
    std::size_t answers_in = 0;
    double slowest = 0.0;
    for (std::size_t j = 0; j < links.size(); ++j) {
      FollowerLink& link = links[j];
      link.cmd.take_each([&](const TwistMsg& msg) {
        const Clock::rep arrived = arrivals[j].at.load();
        const double latency =
            microseconds((arrived != 0 ? Clock::time_point(Clock::duration(arrived)) : Clock::now()) - sent);
        link.command = {msg.linear.x, msg.angular.z};
        if (answered[j]) return;
        answered[j] = true;
        ++answers_in;
        slowest = std::max(slowest, latency);
        if (k >= warmup) each.push_back(latency);
      });
      link.status.take_each([](const RobotStatusMsg&) {});
      link.odom.take_each([](const OdometryMsg&) {});
    }
    if (k >= warmup) {
      if (answers_in == links.size()) {
        last.push_back(slowest);
      } else {
        missing += links.size() - answers_in;
      }
    }
    world.set_command(0, output.command);
    for (std::size_t j = 0; j < links.size(); ++j) world.set_command(j + 1, links[j].command);
    world.advance(t);
  }
  for (ChildProcess& child : children) static_cast<void>(child.stop(5.0));
  std::filesystem::remove_all(dir);

  const Stats a = stats_of(each);
  const Stats b = stats_of(last);
  const Stats w = stats_of(writes);
  std::printf("%2d followers in %zu processes\n", count, children.size());
  std::printf(
      "%2d followers at %.0f Hz, %zu steps: leader state -> follower cmd_vel  median %7.1f us  p90 %7.1f  p99 %7.1f"
      "  max %8.1f  (n = %zu)\n",
      count, rate, steps - warmup, a.median, a.p90, a.p99, a.max, a.count);
  std::printf(
      "%2d followers at %.0f Hz: leader state -> last follower's cmd_vel     median %7.1f us  p90 %7.1f  p99 %7.1f"
      "  max %8.1f  (missed answers: %zu)\n",
      count, rate, b.median, b.p90, b.p99, b.max, missing);
  std::printf(
      "%2d followers at %.0f Hz: leader state's write (the sender's sends)   median %7.1f us  p90 %7.1f  p99 %7.1f"
      "  max %8.1f\n",
      count, rate, w.median, w.p90, w.p99, w.max);
  std::fflush(stdout);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> counts{2, 20};
  std::size_t processes = 0;
  double rate = 50.0;
  double seconds = 20.0;
  std::string executable = FORMATION_EXECUTABLE;
  CLI::App app{"Latency from a leader's state to its followers' commands over Cyclone DDS (a benchmark, not a test)"};
  app.add_option("--followers", counts, "Follower counts to measure, comma separated")
      ->delimiter(',')
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_option("--processes", processes,
                 "Follower processes, the followers split evenly among them (0: a process per follower)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_option("--rate", rate, "Leader state rate, Hz")->check(CLI::Range(1.0, 1000.0))->capture_default_str();
  app.add_option("--seconds", seconds, "Wall seconds per count; the first is warm-up")
      ->check(CLI::Range(2.0, 3600.0))
      ->capture_default_str();
  app.add_option("--formation", executable, "The formation executable")
      ->check(CLI::ExistingFile)
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (std::getenv("CYCLONEDDS_URI") == nullptr) {
    setenv("CYCLONEDDS_URI", ("file://" + shipped_dds_config().string()).c_str(), 1);
  }
  const auto domain = static_cast<std::uint32_t>(100 + getpid() % 100);
  std::printf("bench_dds_latency: %s, Cyclone DDS on loopback, domain %u, %u cores\n", executable.c_str(), domain,
              std::thread::hardware_concurrency());
  try {
    for (const int count : counts) {
      if (!measure(count, processes, rate, seconds, executable, domain)) return 1;
    }
  } catch (const std::exception& error) {
    std::cerr << "bench_dds_latency: " << error.what() << "\n";
    return 1;
  }
  return 0;
}
