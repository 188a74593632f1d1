// Scenario to JSON: every key's value as the default file prints it, so that JSON and YAML cannot disagree.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <string>

#include "scenario_reader.hpp"

namespace formation::io {

namespace {
// The JSON of a value as the default file prints it, so that JSON and YAML cannot disagree.
nlohmann::json yaml_to_json(const YAML::Node& node) {
  if (node.IsSequence()) {
    nlohmann::json array = nlohmann::json::array();
    for (const auto& item : node) array.push_back(yaml_to_json(item));
    return array;
  }
  if (node.IsMap()) {
    nlohmann::json object = nlohmann::json::object();
    for (const auto& entry : node) object[entry.first.Scalar()] = yaml_to_json(entry.second);
    return object;
  }
  if (!node.IsScalar()) return nullptr;
  const std::string& text = node.Scalar();
  const char* const last = text.data() + text.size();
  // Integers stay integers (a count, a seed beyond 2^53) and flags stay flags, so that the document reads
  // back as the same scenario.
  std::int64_t integer = 0;
  if (const auto [end, error] = std::from_chars(text.data(), last, integer); error == std::errc() && end == last) {
    return integer;
  }
  std::uint64_t unsigned_integer = 0;
  if (const auto [end, error] = std::from_chars(text.data(), last, unsigned_integer);
      error == std::errc() && end == last) {
    return unsigned_integer;
  }
  double value = 0.0;
  if (const auto [end, error] = std::from_chars(text.data(), last, value); error == std::errc() && end == last)
    return value;
  if (text == "true" || text == "false") return text == "true";
  return text;
}
}  // namespace

nlohmann::json scenario_to_json(const ScenarioFile& file) {
  nlohmann::json root = nlohmann::json::object();
  for (const detail::Field& field : detail::fields()) {
    std::string pointer = "/" + field.key.name;
    std::replace(pointer.begin(), pointer.end(), '.', '/');
    root[nlohmann::json::json_pointer(pointer)] = yaml_to_json(YAML::Load(field.show(file)));
  }
  return root;
}

}  // namespace formation::io
