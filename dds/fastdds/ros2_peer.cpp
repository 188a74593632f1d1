// A stand-in for a ROS 2 node on rmw_fastrtps, for the cross-vendor tests (dds/tests/test_dds_interop.cpp):
// an eProsima Fast DDS participant, built against Debian's Fast DDS with types that fastddsgen
// generates from dds/idl/*.idl (the ROS 2 type names), that
//   - subscribes to rt/clock and to rt/<listen>/cmd_vel, rt/<listen>/odom and rt/<listen>/status,
//   - publishes a constant geometry_msgs Twist on rt/<command>/cmd_vel once per /clock message,
// and prints every sample it receives, exactly (hexadecimal floating point), for the test to check
// against the run's robots.csv. Its participant is configured as rmw_fastrtps configures it:
//   default          Fast DDS's defaults (rmw_fastrtps on Humble and Jazzy with nothing set);
//   localhost-only   ROS_LOCALHOST_ONLY=1 on Humble: the built-in transports replaced by UDPv4 with
//                    the interface whitelist 127.0.0.1 and shared memory;
//   localhost-range  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST on Jazzy: no multicast listening
//                    locator, a default unicast one, 127.0.0.1 as initial peer.
// Output lines: "ready" once the robot's cmd_vel and odom readers are matched; "status" when the
// robot's first status arrives (data flows from its participant to this one); "clock S N", "cmd_vel LX LY LZ AX AY AZ",
// "odom S N FRAME CHILD PX PY PZ QX QY QZ QW VX VY VZ WX WY WZ", "sent K"; "done" at the end, which
// comes once /clock has been silent for --quiet seconds after it started, or after --seconds.

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>

#include "formation_msgsPubSubTypes.h"
#include "geometry_msgsPubSubTypes.h"
#include "nav_msgsPubSubTypes.h"
#include "rosgraph_msgsPubSubTypes.h"

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

using Clock = std::chrono::steady_clock;

struct Options {
  std::uint32_t domain{0};
  std::string transport{"default"};
  std::string listen{"left"};
  std::string command{"right"};
  double v{0.0};
  double omega{0.0};
  double seconds{60.0};
  double quiet{2.0};
};

double number(const char* text, const char* name) {
  char* end = nullptr;
  const double value = std::strtod(text, &end);
  if (end == text || *end != '\0') throw std::invalid_argument(std::string(name) + ": not a number: " + text);
  return value;
}

Options parse(int argc, char** argv) {
  Options options;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (i + 1 >= argc) throw std::invalid_argument(arg + ": needs a value");
    const char* value = argv[++i];
    if (arg == "--domain") {
      options.domain = static_cast<std::uint32_t>(number(value, "--domain"));
    } else if (arg == "--transport") {
      options.transport = value;
    } else if (arg == "--listen") {
      options.listen = value;
    } else if (arg == "--command") {
      options.command = value;
    } else if (arg == "--v") {
      options.v = number(value, "--v");
    } else if (arg == "--omega") {
      options.omega = number(value, "--omega");
    } else if (arg == "--seconds") {
      options.seconds = number(value, "--seconds");
    } else if (arg == "--quiet") {
      options.quiet = number(value, "--quiet");
    } else {
      throw std::invalid_argument("unknown option " + arg);
    }
  }
  if (options.transport != "default" && options.transport != "localhost-only" &&
      options.transport != "localhost-range") {
    throw std::invalid_argument("--transport: default, localhost-only or localhost-range, not " + options.transport);
  }
  return options;
}

/// The participant QoS rmw_fastrtps builds for `transport` (rmw_fastrtps_shared_cpp's create_participant).
fdds::DomainParticipantQos participant_qos(const std::string& transport) {
  fdds::DomainParticipantQos qos = fdds::PARTICIPANT_QOS_DEFAULT;
  if (transport == "localhost-only") {
    qos.transport().use_builtin_transports = false;
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->interfaceWhiteList.emplace_back("127.0.0.1");
    qos.transport().user_transports.push_back(udp);
    qos.transport().user_transports.push_back(
        std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>());
  } else if (transport == "localhost-range") {
    qos.wire_protocol().builtin.metatrafficMulticastLocatorList.clear();
    qos.wire_protocol().builtin.metatrafficUnicastLocatorList.push_back(rtps::Locator_t());
    rtps::Locator_t peer;
    eprosima::fastrtps::rtps::IPLocator::setIPv4(peer, "127.0.0.1");
    qos.wire_protocol().builtin.initialPeersList.push_back(peer);
  }
  qos.name("formation_ros2_peer");
  return qos;
}

/// rmw_qos_profile_default: reliable, volatile, keep last 10.
fdds::DataReaderQos ros_default_reader() {
  fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = 10;
  return qos;
}

/// rclcpp's ClockQoS: best effort, volatile, keep last 1.
fdds::DataReaderQos ros_clock_reader() {
  fdds::DataReaderQos qos = ros_default_reader();
  qos.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  qos.history().depth = 1;
  return qos;
}

fdds::DataWriterQos ros_default_writer() {
  fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = 10;
  return qos;
}

void print_vector(const geometry_msgs::msg::dds_::Vector3_& v) { std::printf(" %a %a %a", v.x(), v.y(), v.z()); }

int run(const Options& options) {
  fdds::DomainParticipantFactory* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipant* participant =
      factory->create_participant(options.domain, participant_qos(options.transport));
  if (participant == nullptr) throw std::runtime_error("cannot create the participant");
  fdds::TypeSupport clock_type(new rosgraph_msgs::msg::dds_::Clock_PubSubType());
  fdds::TypeSupport twist_type(new geometry_msgs::msg::dds_::Twist_PubSubType());
  fdds::TypeSupport odom_type(new nav_msgs::msg::dds_::Odometry_PubSubType());
  fdds::TypeSupport status_type(new formation_msgs::msg::dds_::RobotStatus_PubSubType());
  for (fdds::TypeSupport* type : {&clock_type, &twist_type, &odom_type, &status_type}) type->register_type(participant);
  fdds::Topic* clock_topic = participant->create_topic("rt/clock", clock_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Topic* listen_cmd = participant->create_topic("rt/" + options.listen + "/cmd_vel", twist_type.get_type_name(),
                                                      fdds::TOPIC_QOS_DEFAULT);
  fdds::Topic* listen_odom =
      participant->create_topic("rt/" + options.listen + "/odom", odom_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Topic* command_topic = participant->create_topic("rt/" + options.command + "/cmd_vel",
                                                         twist_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Topic* listen_status = participant->create_topic("rt/" + options.listen + "/status",
                                                         status_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (clock_topic == nullptr || listen_cmd == nullptr || listen_odom == nullptr || command_topic == nullptr ||
      listen_status == nullptr) {
    throw std::runtime_error("cannot create the topics");
  }
  fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::Publisher* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::DataReader* clock_reader = subscriber->create_datareader(clock_topic, ros_clock_reader());
  fdds::DataReader* cmd_reader = subscriber->create_datareader(listen_cmd, ros_default_reader());
  fdds::DataReader* odom_reader = subscriber->create_datareader(listen_odom, ros_default_reader());
  fdds::DataReader* status_reader = subscriber->create_datareader(listen_status, ros_default_reader());
  fdds::DataWriter* writer = publisher->create_datawriter(command_topic, ros_default_writer());
  if (clock_reader == nullptr || cmd_reader == nullptr || odom_reader == nullptr || status_reader == nullptr ||
      writer == nullptr) {
    throw std::runtime_error("cannot create the readers and the writer");
  }

  geometry_msgs::msg::dds_::Twist_ command;
  command.linear().x(options.v);
  command.angular().z(options.omega);
  bool ready = false;
  bool status_seen = false;
  std::size_t sent = 0;
  const Clock::time_point start = Clock::now();
  std::optional<Clock::time_point> last_clock;
  for (;;) {
    const Clock::time_point now = Clock::now();
    if (std::chrono::duration<double>(now - start).count() > options.seconds) break;
    if (last_clock && std::chrono::duration<double>(now - *last_clock).count() > options.quiet) break;
    if (!ready) {
      fdds::SubscriptionMatchedStatus cmd_status;
      fdds::SubscriptionMatchedStatus odom_status;
      cmd_reader->get_subscription_matched_status(cmd_status);
      odom_reader->get_subscription_matched_status(odom_status);
      if (cmd_status.current_count > 0 && odom_status.current_count > 0) {
        ready = true;
        std::printf("ready\n");
        std::fflush(stdout);
      }
    }
    bool any = false;
    fdds::SampleInfo info;
    formation_msgs::msg::dds_::RobotStatus_ status;
    while (!status_seen && status_reader->take_next_sample(&status, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      status_seen = true;
      std::printf("status\n");
    }
    rosgraph_msgs::msg::dds_::Clock_ clock;
    while (clock_reader->take_next_sample(&clock, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      any = true;
      last_clock = Clock::now();
      std::printf("clock %d %u\n", clock.clock().sec(), clock.clock().nanosec());
      if (writer->write(&command)) ++sent;
    }
    geometry_msgs::msg::dds_::Twist_ twist;
    while (cmd_reader->take_next_sample(&twist, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      any = true;
      std::printf("cmd_vel");
      print_vector(twist.linear());
      print_vector(twist.angular());
      std::printf("\n");
    }
    nav_msgs::msg::dds_::Odometry_ odom;
    while (odom_reader->take_next_sample(&odom, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      any = true;
      const auto& pose = odom.pose().pose();
      std::printf("odom %d %u %s %s %a %a %a %a %a %a %a", odom.header().stamp().sec(), odom.header().stamp().nanosec(),
                  odom.header().frame_id().c_str(), odom.child_frame_id().c_str(), pose.position().x(),
                  pose.position().y(), pose.position().z(), pose.orientation().x(), pose.orientation().y(),
                  pose.orientation().z(), pose.orientation().w());
      print_vector(odom.twist().twist().linear());
      print_vector(odom.twist().twist().angular());
      std::printf("\n");
    }
    if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  std::printf("sent %zu\ndone\n", sent);
  std::fflush(stdout);
  participant->delete_contained_entities();
  factory->delete_participant(participant);
  return 0;
}

}  // namespace

#if defined(__SANITIZE_ADDRESS__)
// Debian's Fast DDS 2.9.1 deletes its statistics readers through a base of another size
// (StatisticsReaderImpl, allocated 64 bytes, freed as 56 in RTPSReader's destructor), which
// AddressSanitizer reports as new-delete-type-mismatch when the participant is deleted. That check
// only is off in this program, where the sanitizers cover the project's code built into it;
// ASAN_OPTIONS still applies on top.
extern "C" const char* __asan_default_options() { return "new_delete_type_mismatch=0"; }
#endif

int main(int argc, char** argv) {
  try {
    return run(parse(argc, argv));
  } catch (const std::exception& error) {
    std::fprintf(stderr, "error: %s\n", error.what());
    return 2;
  }
}
