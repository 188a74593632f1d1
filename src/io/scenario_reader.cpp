// Reading YAML values as the scenario keys' types (the Reader), and the texts its messages and the default file use.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string>

#include "formation/core/validation.hpp"
#include "formation/planning/formation_shape.hpp"
#include "scenario_reader.hpp"

namespace formation::io::detail {

std::string number_text(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  std::string text(buffer, result.ptr);
  if (text.find_first_of(".en") == std::string::npos) text += ".0";
  return text;
}

std::string degrees_text(double radians) { return number_text(std::round(rad_to_deg(radians) * 1e9) / 1e9); }

int line_of(const YAML::Node& node) { return node.Mark().line >= 0 ? node.Mark().line + 1 : 0; }

// User text inside a message, quoted: printable ASCII as is, quotes and backslashes escaped, control
// characters and other bytes as \n, \t, \r or \xNN, so that a message is always one clean line; a text
// longer than 40 bytes is cut there and marked with its length.
std::string shown(const std::string& text) {
  constexpr std::size_t kShownBytes = 40;
  constexpr char kHex[] = "0123456789abcdef";
  std::string out = "\"";
  for (std::size_t i = 0; i < std::min(text.size(), kShownBytes); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c < 0x20 || c >= 0x7f) {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0xf];
    } else {
      out += static_cast<char>(c);
    }
  }
  out += "\"";
  if (text.size() > kShownBytes) out += "\u2026 (" + std::to_string(text.size()) + " bytes)";
  return out;
}

[[noreturn]] void Reader::fail(const YAML::Node& node, const std::string& key, const std::string& message) const {
  throw ScenarioError(source, line_of(node), key, message);
}

void Reader::require_unquoted(const YAML::Node& node, const std::string& key, const std::string& what) const {
  if (node.Tag() == "!" || node.Tag() == "tag:yaml.org,2002:str") {
    fail(node, key,
         "expected " + what + ", got the quoted string " + shown(node.Scalar()) + " (write a number without quotes)");
  }
}

double Reader::number(const YAML::Node& node, const std::string& key) const {
  if (!node.IsScalar()) fail(node, key, "expected a number");
  require_unquoted(node, key, "a number");
  try {
    return node.as<double>();
  } catch (const YAML::Exception&) {
    fail(node, key, "expected a number, got " + shown(node.Scalar()));
  }
}

double Reader::number(const YAML::Node& node, const std::string& key, const Range& range,
                      const std::string& unit) const {
  const double value = number(node, key);
  if (const std::string refusal = range.refusal(value, unit); !refusal.empty()) fail(node, key, refusal);
  return value;
}

int Reader::integer(const YAML::Node& node, const std::string& key) const {
  if (!node.IsScalar()) fail(node, key, "expected an integer");
  require_unquoted(node, key, "an integer");
  try {
    return node.as<int>();
  } catch (const YAML::Exception&) {
    fail(node, key, "expected an integer, got " + shown(node.Scalar()));
  }
}

int Reader::integer(const YAML::Node& node, const std::string& key, const Range& range) const {
  const int value = integer(node, key);
  if (const std::string refusal = range.refusal(value, ""); !refusal.empty()) fail(node, key, refusal);
  return value;
}

std::string Reader::text(const YAML::Node& node, const std::string& key) const {
  if (!node.IsScalar()) fail(node, key, "expected a string");
  return node.Scalar();
}

std::string Reader::robot_name(const YAML::Node& node, const std::string& key) const {
  const std::string name = text(node, key);
  if (name.empty()) fail(node, key, "must not be empty");
  if (!is_robot_name(name)) fail(node, key, shown(name) + " is not a robot name: " + std::string(kRobotNameRule));
  return name;
}

void Reader::require_length(const YAML::Node& node, const std::string& key, std::size_t limit) const {
  if (node.size() > limit) fail(node, key, list_refusal(node.size(), limit));
}

void Reader::check_keys(const YAML::Node& node, const std::string& prefix, const std::vector<std::string>& known) {
  if (!node.IsMap()) {
    fail(node, prefix,
         (prefix.empty() ? "the document must be a YAML mapping with keys " : "expected a mapping with keys ") +
             join(known));
  }
  for (const auto& entry : node) {
    const std::string name = entry.first.Scalar();
    // A key of control characters, quotes or other bytes, or a very long one, is shown escaped and cut:
    // it may hold anything.
    const bool plain =
        !name.empty() && name.size() <= kMaxRobotNameLength &&
        std::all_of(name.begin(), name.end(), [](char c) { return c >= 0x20 && c < 0x7f && c != '"' && c != '\\'; });
    const std::string key = join_key(prefix, plain ? name : shown(name));
    // yaml-cpp accepts a repeated key without a word (a lookup finds the first, iteration sees both);
    // a value set twice is a mistake.
    if (const auto [seen, added] = lines.try_emplace(key, line_of(entry.first)); !added) {
      fail(entry.first, key, "set twice (first on line " + std::to_string(seen->second) + ")");
    }
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      const std::string suggestion = plain ? nearest_key(name, known) : std::string();
      fail(entry.first, key,
           "unknown key" + (suggestion.empty() ? "; known keys: " + join(known)
                                               : "; did you mean \"" + join_key(prefix, suggestion) + "\"?"));
    }
  }
}

std::string Reader::join(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& name : names) out += (out.empty() ? "" : ", ") + name;
  return out;
}

}  // namespace formation::io::detail
