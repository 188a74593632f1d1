#pragma once
// Scenario files: YAML in, a validated Scenario out, with every error pointing at the file, the line
// and the key. Every key is optional; the table of keys is the single source of the defaults, the
// commented default file and the README's key table.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/sim/scenario.hpp"

namespace formation::io {

/// A scenario that cannot be used: "file:line: key: what is wrong".
class ScenarioError : public std::runtime_error {
 public:
  ScenarioError(const std::string& source, int line, const std::string& key, const std::string& message);
  [[nodiscard]] int line() const noexcept { return line_; }
  [[nodiscard]] const std::string& key() const noexcept { return key_; }

 private:
  int line_;
  std::string key_;
};

/// Parses and validates a scenario; `source` names it in messages.
[[nodiscard]] Scenario parse_scenario(const std::string& text, const std::string& source);

/// Reads, parses and validates a scenario file.
[[nodiscard]] Scenario load_scenario(const std::filesystem::path& file);

/// The default scenario as a commented YAML file that parses back to Scenario{}.
[[nodiscard]] std::string default_scenario_yaml();

/// The scenario's keys and values as nested JSON (angles in degrees under their `_deg` keys).
[[nodiscard]] nlohmann::json scenario_to_json(const Scenario& scenario);

/// One documented key, for the README's table.
struct KeyDoc {
  std::string key;
  std::string default_value;
  std::string unit;
  std::string meaning;
};
[[nodiscard]] std::vector<KeyDoc> scenario_keys();

/// The key among `candidates` closest to `key` by edit distance, or "" when none is close.
[[nodiscard]] std::string nearest_key(const std::string& key, const std::vector<std::string>& candidates);

}  // namespace formation::io
