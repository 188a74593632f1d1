#include "formation/dds/message_definitions.hpp"

#include <openssl/evp.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdint>
#include <functional>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <unordered_set>
#include <vector>

// message_types() is defined in message_definitions_data.cpp, which dds/CMakeLists.txt generates
// from the .msg files.

namespace formation::dds {

namespace {

const MessageType* find_type(std::string_view ros_name) {
  const auto types = message_types();
  const auto found =
      std::find_if(types.begin(), types.end(), [&](const MessageType& type) { return type.ros_name == ros_name; });
  return found == types.end() ? nullptr : &*found;
}

const MessageType& known_type(std::string_view ros_name) {
  const MessageType* type = find_type(ros_name);
  if (type == nullptr) {
    throw std::invalid_argument("unknown message type '" + std::string(ros_name) +
                                "': not one of the runtime's message types (formation::dds::message_types())");
  }
  return *type;
}

std::string_view package_of(std::string_view ros_name) { return ros_name.substr(0, ros_name.find('/')); }

// --- type descriptions (rosidl_generator_type_description) ---

/// type_description_interfaces/msg/FieldType: the ids of the value types, and the offsets of the
/// array, bounded sequence and unbounded sequence variants.
constexpr std::uint8_t kFieldTypeNestedType = 1;
constexpr std::uint8_t kFieldTypeString = 17;
constexpr std::uint8_t kFieldTypeBoundedString = 21;
constexpr std::uint8_t kFieldTypeArrayOffset = 48;
constexpr std::uint8_t kFieldTypeUnboundedSequenceOffset = 144;

/// The .msg primitive types as rosidl maps them to IDL and then to FieldType ids (`char` is uint8,
/// `byte` is octet in ROS 2).
std::optional<std::uint8_t> primitive_type_id(std::string_view name) {
  static constexpr std::array<std::pair<std::string_view, std::uint8_t>, 14> kIds{{
      {"int8", 2},
      {"uint8", 3},
      {"char", 3},
      {"int16", 4},
      {"uint16", 5},
      {"int32", 6},
      {"uint32", 7},
      {"int64", 8},
      {"uint64", 9},
      {"float32", 10},
      {"float64", 11},
      {"bool", 15},
      {"byte", 16},
      {"string", kFieldTypeString},
  }};
  for (const auto& [msg_name, id] : kIds) {
    if (msg_name == name) return id;
  }
  return std::nullopt;
}

struct FieldDescription {
  std::string name;
  unsigned type_id = 0;
  unsigned long capacity = 0;
  unsigned long string_capacity = 0;
  std::string nested_type_name;
};

[[noreturn]] void bad_definition(std::string_view type, std::size_t line, const std::string& why) {
  throw std::logic_error("message definition " + std::string(type) + ", line " + std::to_string(line) + ": " + why);
}

unsigned long parse_count(std::string_view text, std::string_view type, std::size_t line) {
  if (text.empty() || text.size() > 9 ||
      !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    bad_definition(type, line, "'" + std::string(text) + "' is not a size (1 to 9 digits)");
  }
  const unsigned long count = std::stoul(std::string(text));
  if (count == 0) bad_definition(type, line, "a size of 0");
  return count;
}

bool is_field_name(std::string_view name) {
  if (name.empty() || !std::isalpha(static_cast<unsigned char>(name.front()))) return false;
  return std::all_of(name.begin(), name.end(),
                     [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; });
}

/// The fields of a .msg text as rosidl's parser reads them: comments and constants dropped, default
/// values ignored (they are not part of the hash). Supports the forms these messages use: primitives,
/// `string` and `string<=N`, nested types (`pkg/Type` or `Type` of the same package), fixed arrays
/// `T[N]` and unbounded sequences `T[]`.
std::vector<FieldDescription> parse_fields(const MessageType& type) {
  std::vector<FieldDescription> fields;
  std::size_t line_number = 0;
  std::size_t start = 0;
  const std::string_view text = type.definition;
  while (start < text.size()) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    std::string_view line = text.substr(start, end - start);
    start = end + 1;
    ++line_number;
    line = line.substr(0, line.find('#'));
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string_view::npos) continue;
    line = line.substr(first, line.find_last_not_of(" \t\r") - first + 1);

    const std::size_t type_end = line.find_first_of(" \t");
    if (type_end == std::string_view::npos) bad_definition(type.ros_name, line_number, "a type without a name");
    std::string_view type_token = line.substr(0, type_end);
    std::string_view rest = line.substr(line.find_first_not_of(" \t", type_end));
    if (rest.find('=') != std::string_view::npos) continue;  // a constant: not a field
    const std::string_view name = rest.substr(0, rest.find_first_of(" \t"));
    if (!is_field_name(name))
      bad_definition(type.ros_name, line_number, "'" + std::string(name) + "' is not a field name");

    FieldDescription field;
    field.name = std::string(name);
    unsigned offset = 0;
    if (type_token.back() == ']') {
      const std::size_t open = type_token.find('[');
      if (open == std::string_view::npos) bad_definition(type.ros_name, line_number, "']' without '['");
      const std::string_view bound = type_token.substr(open + 1, type_token.size() - open - 2);
      if (bound.empty()) {
        offset = kFieldTypeUnboundedSequenceOffset;
      } else if (bound.starts_with("<=")) {
        bad_definition(type.ros_name, line_number, "bounded sequences are not supported");
      } else {
        offset = kFieldTypeArrayOffset;
        field.capacity = parse_count(bound, type.ros_name, line_number);
      }
      type_token = type_token.substr(0, open);
    }
    unsigned value_type = 0;
    if (type_token.starts_with("string<=")) {
      value_type = kFieldTypeBoundedString;
      field.string_capacity = parse_count(type_token.substr(8), type.ros_name, line_number);
    } else if (const auto id = primitive_type_id(type_token)) {
      value_type = *id;
    } else {
      const std::size_t slash = type_token.find('/');
      const std::string nested =
          slash == std::string_view::npos
              ? std::string(package_of(type.ros_name)) + "/msg/" + std::string(type_token)
              : std::string(type_token.substr(0, slash)) + "/msg/" + std::string(type_token.substr(slash + 1));
      if (find_type(nested) == nullptr)
        bad_definition(type.ros_name, line_number, "unknown type '" + std::string(type_token) + "'");
      value_type = kFieldTypeNestedType;
      field.nested_type_name = nested;
    }
    field.type_id = value_type + offset;
    fields.push_back(std::move(field));
  }
  if (fields.empty()) bad_definition(type.ros_name, line_number, "no fields");
  return fields;
}

/// One IndividualTypeDescription as rosidl serializes it for hashing (no default_value).
std::string individual_json(std::string_view type_name, const std::vector<FieldDescription>& fields) {
  std::string json = "{\"type_name\": \"" + std::string(type_name) + "\", \"fields\": [";
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const FieldDescription& field = fields[i];
    if (i > 0) json += ", ";
    json += "{\"name\": \"" + field.name + "\", \"type\": {\"type_id\": " + std::to_string(field.type_id) +
            ", \"capacity\": " + std::to_string(field.capacity) +
            ", \"string_capacity\": " + std::to_string(field.string_capacity) + ", \"nested_type_name\": \"" +
            field.nested_type_name + "\"}}";
  }
  return json + "]}";
}

// --- rosbag2's ros2msg schema (rosbag2_cpp/message_definitions/local_message_definition_source.cpp) ---

/// The dependencies rosbag2 finds in a .msg text: the first word of every line that is not a
/// primitive, qualified with the package when it has none, in std::set order.
std::set<std::string> rosbag2_dependencies(std::string_view text, std::string_view package) {
  // rosbag2's pattern, (?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+, read line by line: std::regex trips
  // GCC 12's -Wmaybe-uninitialized in optimised sanitizer builds.
  static const std::unordered_set<std::string> kPrimitives{"bool",   "byte",  "char",   "float32", "float64",
                                                           "int8",   "uint8", "int16",  "uint16",  "int32",
                                                           "uint32", "int64", "uint64", "string"};
  const auto is_name_char = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '/';
  };
  const auto is_space = [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; };
  std::set<std::string> dependencies;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    const std::string_view line = text.substr(start, end - start);
    start = end + 1;
    std::size_t i = 0;
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t first = i;
    while (i < line.size() && is_name_char(line[i])) ++i;
    if (i == first) continue;
    const std::string name(line.substr(first, i - first));
    if (i < line.size() && line[i] == '[') {
      const std::size_t close = line.find(']', i);
      if (close == std::string_view::npos) continue;
      i = close + 1;
    }
    if (i < line.size() && !is_space(line[i])) continue;  // the end of the line is the pattern's \n
    if (kPrimitives.contains(name)) continue;
    dependencies.insert(name.find('/') == std::string::npos ? std::string(package) + "/" + name : name);
  }
  return dependencies;
}

/// "pkg/Type" (rosbag2's dependency names) to the type it names.
const MessageType& dependency_type(const std::string& name, std::string_view root) {
  const std::size_t slash = name.find('/');
  const MessageType* type = find_type(name.substr(0, slash) + "/msg/" + name.substr(slash + 1));
  if (type == nullptr) {
    throw std::logic_error("message definition of " + std::string(root) + ": no definition for dependency " + name);
  }
  return *type;
}

}  // namespace

std::string type_description_json(std::string_view ros_name) {
  const MessageType& top = known_type(ros_name);
  const std::vector<FieldDescription> top_fields = parse_fields(top);
  std::set<std::string> referenced;
  std::vector<std::string> pending;
  for (const FieldDescription& field : top_fields) {
    if (!field.nested_type_name.empty()) pending.push_back(field.nested_type_name);
  }
  while (!pending.empty()) {
    const std::string name = pending.back();
    pending.pop_back();
    if (!referenced.insert(name).second) continue;
    for (const FieldDescription& field : parse_fields(known_type(name))) {
      if (!field.nested_type_name.empty()) pending.push_back(field.nested_type_name);
    }
  }
  std::string json =
      "{\"type_description\": " + individual_json(top.ros_name, top_fields) + ", \"referenced_type_descriptions\": [";
  bool first = true;
  for (const std::string& name : referenced) {
    if (!first) json += ", ";
    first = false;
    json += individual_json(name, parse_fields(known_type(name)));
  }
  return json + "]}";
}

std::string type_hash(std::string_view ros_name) {
  const std::string json = type_description_json(ros_name);
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int size = 0;
  if (EVP_Digest(json.data(), json.size(), digest.data(), &size, EVP_sha256(), nullptr) != 1 || size != 32) {
    throw std::runtime_error("type_hash(" + std::string(ros_name) + "): OpenSSL SHA-256 failed");
  }
  static constexpr std::string_view kHex = "0123456789abcdef";
  std::string hash = "RIHS01_";
  for (unsigned int i = 0; i < size; ++i) {
    hash += kHex[digest[i] >> 4];
    hash += kHex[digest[i] & 0x0f];
  }
  return hash;
}

std::string ros2msg_schema(std::string_view ros_name) {
  const MessageType& root = known_type(ros_name);
  static const std::string kSeparator(80, '=');
  // rosbag2 appends each dependency once, depth first, the first time it is met; the root is not
  // among the dependencies it has seen.
  std::set<std::string> seen;
  const std::function<std::string(const MessageType&)> append = [&](const MessageType& type) {
    std::string result(type.definition);
    for (const std::string& dependency : rosbag2_dependencies(type.definition, package_of(type.ros_name))) {
      if (!seen.insert(dependency).second) continue;
      result += "\n" + kSeparator + "\nMSG: " + dependency + "\n";
      result += append(dependency_type(dependency, root.ros_name));
    }
    return result;
  };
  return append(root);
}

}  // namespace formation::dds
