#pragma once
// The ROS 2 message definitions of every type the runtime publishes or records (the .msg texts in
// dds/msg/ and dds/formation_msgs/msg/, embedded at build time), with what ROS 2 tools derive from
// them: the rosbag2 `ros2msg` schema of a type and its REP 2011 type hash.

#include <span>
#include <string>
#include <string_view>

namespace formation::dds {

struct MessageType {
  std::string_view ros_name;    // "geometry_msgs/msg/Twist"
  std::string_view dds_name;    // "geometry_msgs::msg::dds_::Twist_"
  std::string_view definition;  // the .msg text as ROS 2 installs it
};

/// Every message type the runtime publishes or records, with every type they depend on, sorted by
/// ros_name.
[[nodiscard]] std::span<const MessageType> message_types();

/// The rosbag2 MCAP `ros2msg` schema data for a type: its .msg text, then every dependency's text,
/// exactly as rosbag2 (rosbag2_cpp LocalMessageDefinitionSource) concatenates them. Throws
/// std::invalid_argument naming an unknown type.
[[nodiscard]] std::string ros2msg_schema(std::string_view ros_name);

/// "RIHS01_<64 lowercase hex>" as rosidl computes it (REP 2011 type description hash). Throws as above.
[[nodiscard]] std::string type_hash(std::string_view ros_name);

/// The JSON text that type_hash() hashes: rosidl_generator_type_description's type description of
/// the type and of every type it references (sorted by name), without default values, serialized
/// as Python's json.dumps does with separators (", ", ": "). Throws as above.
[[nodiscard]] std::string type_description_json(std::string_view ros_name);

}  // namespace formation::dds
