// The embedded ROS 2 message definitions: REP 2011 type hashes against the values rosidl generated
// for ROS 2 (and, for every type, against an independent Python computation), rosbag2's ros2msg
// schema layout, and the refusal of unknown types. And docs/foxglove-layout.json, which draws the
// recorded topics.

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "formation/dds/entities.hpp"
#include "formation/dds/message_definitions.hpp"
#include "formation/dds/messages.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/scenario.hpp"

namespace formation::dds {
namespace {

std::string definition_of(std::string_view ros_name) {
  for (const MessageType& type : message_types()) {
    if (type.ros_name == ros_name) return std::string(type.definition);
  }
  ADD_FAILURE() << "no definition of " << ros_name;
  return {};
}

// The hashes rosidl_generator_type_description computed for the ROS 2 packages, as its generated C
// code (<type>__description.c, <type>__struct.h) carries them: the same value appears in the
// generated code of many unrelated ROS 2 packages that reference these types.
TEST(DdsTypeHash, EqualsTheHashesRosidlGeneratedForRos2) {
  const std::map<std::string, std::string> rosidl = {
      {"builtin_interfaces/msg/Time", "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"},
      {"std_msgs/msg/Header", "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01"},
      {"geometry_msgs/msg/Vector3", "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d"},
      {"geometry_msgs/msg/Twist", "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"},
      {"geometry_msgs/msg/Point", "RIHS01_6963084842a9b04494d6b2941d11444708d892da2f4b09843b9c43f42a7f6881"},
      {"geometry_msgs/msg/Quaternion", "RIHS01_8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684"},
      {"geometry_msgs/msg/Pose", "RIHS01_d501954e9476cea2996984e812054b68026ae0bfae789d9a10b23daf35cc90fa"},
      {"geometry_msgs/msg/Pose2D", "RIHS01_d68efa5b46e70f7b16ca23085474fdac5a44b638783ec42f661da64da4724ccc"},
      {"geometry_msgs/msg/PoseStamped", "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8"},
      {"geometry_msgs/msg/PoseWithCovariance",
       "RIHS01_9a7c0fd234b7f45c6098745ecccd773ca1085670e64107135397aee31c02e1bb"},
      {"geometry_msgs/msg/TwistWithCovariance",
       "RIHS01_49f574f033f095d8b6cd1beaca5ca7925e296e84af1716d16c89d38b059c8c18"},
      {"nav_msgs/msg/Odometry", "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"},
      {"nav_msgs/msg/Path", "RIHS01_1957a5bb3cee5da65c4e52e52b65a93df227efce4c20f8458b36e73066ca334b"},
      {"sensor_msgs/msg/JointState", "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"},
      {"rosgraph_msgs/msg/Clock", "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564"},
      {"rmw_dds_common/msg/Gid", "RIHS01_ab6f21cfbb0a6dbb837161e1110c2051a2850ed9f9c53944d7115d9bcebedf71"},
      {"rmw_dds_common/msg/NodeEntitiesInfo",
       "RIHS01_8ffef65ee2d088c63b1e8fcd31e800ba9fc8dbe0ee15ca60d1676de5218087a7"},
      {"rmw_dds_common/msg/ParticipantEntitiesInfo",
       "RIHS01_91a0593bacdcc50ea9bdcf849a938b128412cc1ea821245c663bcd26f83c295e"},
  };
  for (const auto& [name, hash] : rosidl) EXPECT_EQ(type_hash(name), hash) << name;
}

TEST(DdsTypeHash, TheDescriptionIsRosidlsJson) {
  EXPECT_EQ(type_description_json("geometry_msgs/msg/Twist"),
            "{\"type_description\": {\"type_name\": \"geometry_msgs/msg/Twist\", \"fields\": ["
            "{\"name\": \"linear\", \"type\": {\"type_id\": 1, \"capacity\": 0, \"string_capacity\": 0, "
            "\"nested_type_name\": \"geometry_msgs/msg/Vector3\"}}, "
            "{\"name\": \"angular\", \"type\": {\"type_id\": 1, \"capacity\": 0, \"string_capacity\": 0, "
            "\"nested_type_name\": \"geometry_msgs/msg/Vector3\"}}]}, "
            "\"referenced_type_descriptions\": [{\"type_name\": \"geometry_msgs/msg/Vector3\", \"fields\": ["
            "{\"name\": \"x\", \"type\": {\"type_id\": 11, \"capacity\": 0, \"string_capacity\": 0, "
            "\"nested_type_name\": \"\"}}, "
            "{\"name\": \"y\", \"type\": {\"type_id\": 11, \"capacity\": 0, \"string_capacity\": 0, "
            "\"nested_type_name\": \"\"}}, "
            "{\"name\": \"z\", \"type\": {\"type_id\": 11, \"capacity\": 0, \"string_capacity\": 0, "
            "\"nested_type_name\": \"\"}}]}]}");
}

// Every type, the project's own included, against dds/tests/type_hash_reference.py, which parses the
// same .msg files with its own code and hashes with Python's json and hashlib.
TEST(DdsTypeHash, EveryTypeEqualsAnIndependentPythonComputation) {
  const std::string command = std::string(FORMATION_PYTHON3) + " " + FORMATION_DDS_SOURCE_DIR +
                              "/tests/type_hash_reference.py " + FORMATION_DDS_SOURCE_DIR + "/msg " +
                              FORMATION_DDS_SOURCE_DIR + "/formation_msgs/msg";
  const std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  ASSERT_NE(pipe, nullptr) << command;
  std::string output;
  char buffer[4096];
  while (const std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe.get())) output.append(buffer, n);
  std::map<std::string, std::string> python;
  std::istringstream lines(output);
  for (std::string name, hash; lines >> name >> hash;) python[name] = hash;
  ASSERT_EQ(python.size(), message_types().size()) << output;
  for (const MessageType& type : message_types()) {
    EXPECT_EQ(type_hash(type.ros_name), python[std::string(type.ros_name)]) << type.ros_name;
  }
}

TEST(DdsMessageDefinitions, EveryRuntimeTypeIsDefinedUnderItsDdsName) {
  std::set<std::string> dds_names;
  for (const MessageType& type : message_types()) {
    dds_names.insert(std::string(type.dds_name));
    std::string expected(type.ros_name);
    expected.replace(expected.find("/msg/"), 5, "::msg::dds_::");
    EXPECT_EQ(type.dds_name, expected + "_");
    EXPECT_TRUE(type.definition.ends_with("\n")) << type.ros_name;
  }
  for (const dds_topic_descriptor_t* descriptor :
       {Descriptor<TwistMsg>::get(), Descriptor<OdometryMsg>::get(), Descriptor<JointStateMsg>::get(),
        Descriptor<ClockMsg>::get(), Descriptor<FrameBroadcastMsg>::get(), Descriptor<UwbRangesMsg>::get(),
        Descriptor<RobotStatusMsg>::get(), Descriptor<NeighborStateMsg>::get()}) {
    EXPECT_TRUE(dds_names.contains(descriptor->m_typename)) << descriptor->m_typename;
  }
  for (const char* recorded : {"geometry_msgs::msg::dds_::PoseStamped_", "nav_msgs::msg::dds_::Path_",
                               "rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"}) {
    EXPECT_TRUE(dds_names.contains(recorded)) << recorded;
  }
}

TEST(DdsRos2msgSchema, TheTextThenEachDependencyAfterRosbag2sSeparator) {
  const std::string separator(80, '=');
  EXPECT_EQ(ros2msg_schema("geometry_msgs/msg/Twist"), definition_of("geometry_msgs/msg/Twist") + "\n" + separator +
                                                           "\nMSG: geometry_msgs/Vector3\n" +
                                                           definition_of("geometry_msgs/msg/Vector3"));
  // A primitive-only type has no dependencies.
  EXPECT_EQ(ros2msg_schema("builtin_interfaces/msg/Time"), definition_of("builtin_interfaces/msg/Time"));
}

// rosbag2 walks the dependencies depth first in sorted order and writes each one once.
TEST(DdsRos2msgSchema, DependenciesInRosbag2sOrderEachOnce) {
  const auto dependencies = [](const std::string& schema) {
    std::vector<std::string> names;
    std::istringstream lines(schema);
    for (std::string line; std::getline(lines, line);) {
      if (line.starts_with("MSG: ")) names.push_back(line.substr(5));
    }
    return names;
  };
  EXPECT_EQ(
      dependencies(ros2msg_schema("nav_msgs/msg/Odometry")),
      (std::vector<std::string>{"geometry_msgs/PoseWithCovariance", "geometry_msgs/Pose", "geometry_msgs/Point",
                                "geometry_msgs/Quaternion", "geometry_msgs/TwistWithCovariance", "geometry_msgs/Twist",
                                "geometry_msgs/Vector3", "std_msgs/Header", "builtin_interfaces/Time"}));
  EXPECT_EQ(dependencies(ros2msg_schema("nav_msgs/msg/Path")),
            (std::vector<std::string>{"geometry_msgs/PoseStamped", "geometry_msgs/Pose", "geometry_msgs/Point",
                                      "geometry_msgs/Quaternion", "std_msgs/Header", "builtin_interfaces/Time"}));
  // Package-relative names (UwbRange in formation_msgs) get their package; constants are not types.
  EXPECT_EQ(dependencies(ros2msg_schema("formation_msgs/msg/UwbRanges")),
            (std::vector<std::string>{"formation_msgs/UwbRange", "std_msgs/Header", "builtin_interfaces/Time"}));
  EXPECT_EQ(dependencies(ros2msg_schema("formation_msgs/msg/RobotStatus")),
            (std::vector<std::string>{"geometry_msgs/Twist", "geometry_msgs/Vector3", "std_msgs/Header",
                                      "builtin_interfaces/Time"}));
  EXPECT_EQ(dependencies(ros2msg_schema("rmw_dds_common/msg/ParticipantEntitiesInfo")),
            (std::vector<std::string>{"rmw_dds_common/Gid", "rmw_dds_common/NodeEntitiesInfo"}));
}

TEST(DdsMessageDefinitions, UnknownTypesAreRefusedByName) {
  for (const std::string name : {"geometry_msgs/msg/Wrench", "geometry_msgs/Twist", ""}) {
    for (const auto& call :
         {+[](const std::string& n) { return type_hash(n); }, +[](const std::string& n) { return ros2msg_schema(n); },
          +[](const std::string& n) { return type_description_json(n); }}) {
      try {
        static_cast<void>(call(name));
        ADD_FAILURE() << "accepted '" << name << "'";
      } catch (const std::invalid_argument& error) {
        EXPECT_NE(std::string(error.what()).find("unknown message type '" + name + "'"), std::string::npos)
            << error.what();
      }
    }
  }
}

TEST(DdsGraph, NodeNamesMustBeRos2NamesAndANodeIsAnnouncedOnce) {
  Participant participant(160 + static_cast<std::uint32_t>(getpid() % 20));  // no traffic: any domain
  for (const std::string& name : {std::string(), std::string("3d"), std::string("a-b"), std::string(257, 'a')}) {
    try {
      participant.announce_node(name);
      ADD_FAILURE() << "accepted node name '" << name << "'";
    } catch (const std::invalid_argument& error) {
      EXPECT_NE(std::string(error.what()).find("ROS 2 node name \"" + name + "\": must be 1 to 256 letters"),
                std::string::npos)
          << error.what();
    }
  }
  participant.announce_node(std::string(256, 'a'));
  participant.announce_node("left");  // a second node on the participant, as a component container hosts
  try {
    participant.announce_node("left");
    ADD_FAILURE() << "announced left twice";
  } catch (const std::logic_error& error) {
    EXPECT_EQ(std::string(error.what()), "participant already hosts node left");
  }
}

// The layout is what Foxglove imports: JSON with a panel tree over configById. Every topic it draws is
// one a recording of the default scenario holds (the robots' topics, /clock and the references), and
// it draws every robot's pose and reference path and every robot's cmd_vel.
// What a node's listeners rely on (robot_node.cpp): a trigger from another thread ends the main thread's
// wait, one that comes before the wait ends it at once, and only a reset lets the next wait block.
TEST(DdsWaitSet, AGuardConditionEndsEveryWaitUntilItIsReset) {
  Participant participant(160 + static_cast<std::uint32_t>(getpid() % 20));  // no traffic: any domain
  GuardCondition guard(participant);
  WaitSet waitset(participant);
  waitset.attach(guard.get());
  EXPECT_FALSE(waitset.wait(0.0));
  std::thread listener([&guard] { guard.trigger(); });
  EXPECT_TRUE(waitset.wait(600.0));
  listener.join();
  EXPECT_TRUE(waitset.wait(0.0));
  EXPECT_TRUE(waitset.wait(0.0));
  guard.reset();
  EXPECT_FALSE(waitset.wait(0.0));
  guard.trigger();
  EXPECT_TRUE(waitset.wait(600.0));
}

TEST(DdsFoxgloveLayout, DrawsOnlyTopicsTheDefaultScenarioRecords) {
  std::ifstream in(std::string(FORMATION_DDS_SOURCE_DIR) + "/../docs/foxglove-layout.json");
  ASSERT_TRUE(in.good());
  const nlohmann::json layout = nlohmann::json::parse(in);  // throws on invalid JSON
  const nlohmann::json& panels = layout.at("configById");

  std::set<std::string> recorded{"/clock"};
  std::set<std::string> robots;
  for (const RobotPlan& robot : plan_scenario(Scenario{}).robots) {
    robots.insert(robot.name);
    for (const char* topic :
         {"cmd_vel", "odom", "joint_states", "uwb/ranges", "leader_state", "status", "reference", "reference_pose"}) {
      recorded.insert("/" + robot.name + "/" + topic);
    }
  }
  std::set<std::string> drawn_3d;
  std::set<std::string> plotted;
  for (const auto& [id, config] : panels.items()) {
    if (id.starts_with("3D!")) {
      EXPECT_EQ(config.at("followTf"), "map");
      for (const auto& [topic, settings] : config.at("topics").items()) {
        drawn_3d.insert(topic);
        EXPECT_TRUE(settings.at("visible").get<bool>()) << topic;
      }
    } else if (id.starts_with("Plot!")) {
      for (const nlohmann::json& path : config.at("paths")) {
        const std::string value = path.at("value");
        plotted.insert(value);
        // A message path is the topic, then '.' and the field ("/left/odom.pose.pose.position.x").
        EXPECT_TRUE(recorded.contains(value.substr(0, value.find('.')))) << value;
      }
    } else {
      ADD_FAILURE() << "unexpected panel " << id;
    }
  }
  for (const std::string& topic : drawn_3d) EXPECT_TRUE(recorded.contains(topic)) << topic;
  for (const std::string& robot : robots) {
    EXPECT_TRUE(drawn_3d.contains("/" + robot + "/odom")) << robot;
    EXPECT_TRUE(drawn_3d.contains("/" + robot + "/reference")) << robot;
    EXPECT_TRUE(plotted.contains("/" + robot + "/cmd_vel.linear.x")) << robot;
    EXPECT_TRUE(plotted.contains("/" + robot + "/cmd_vel.angular.z")) << robot;
  }
  // Every panel the tree shows is configured, and every configured panel is shown.
  std::set<std::string> shown;
  const std::function<void(const nlohmann::json&)> collect = [&](const nlohmann::json& node) {
    if (node.is_string()) {
      shown.insert(node.get<std::string>());
    } else {
      collect(node.at("first"));
      collect(node.at("second"));
    }
  };
  collect(layout.at("layout"));
  std::set<std::string> configured;
  for (const auto& [id, config] : panels.items()) configured.insert(id);
  EXPECT_EQ(shown, configured);
}

}  // namespace
}  // namespace formation::dds
