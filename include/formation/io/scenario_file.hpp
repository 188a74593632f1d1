#pragma once
// Scenario files: YAML in, a validated ScenarioFile (the Scenario and what a run writes) out, with every
// error pointing at the file, the line and the key. Every key is optional; the keys are those the
// parameter structs declare (ScenarioFile::keys()), the single source of the loader, the defaults, the
// commented default file and the key table of docs/scenario-keys.md.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/core/parameters.hpp"
#include "formation/core/validation.hpp"
#include "formation/io/output_params.hpp"
#include "formation/sim/scenario.hpp"

namespace formation::io {

/// A whole scenario file: the Scenario the planner and the simulator take, and the output keys, which
/// only the commands that write a run's files read.
struct ScenarioFile {
  Scenario scenario;
  OutputParams output;

  /// Every key of the file in its order: the Scenario's, with the output keys after the sim keys.
  static const std::vector<Key<ScenarioFile>>& keys();

  /// Validates the scenario, then the output keys, alone and against the scenario; throws
  /// ParameterError naming the key.
  void validate() const;
};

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

/// The largest scenario file load_scenario reads: 16 MiB. The largest scenario the key table allows
/// (10 000 followers, 1000 waypoints, 1000 faults of each kind) is under 2 MiB of YAML; a bigger file is
/// a mistaken path (a log, an image), and refusing it before reading keeps it out of memory.
inline constexpr std::uintmax_t kMaxScenarioFileBytes = 16U * 1024U * 1024U;

/// The most YAML nodes (scalars, lists and mappings) a scenario may hold, counted by a streaming pass
/// before the document is built: yaml-cpp needs about 500 bytes and 8 µs per node, so a 16 MiB file of
/// `[1,1,1,...]` (8 million nodes) would take 4 GB and a minute. The largest scenario the key table
/// allows holds about 120 000 nodes.
inline constexpr std::size_t kMaxScenarioNodes = 250000;

/// Parses and validates a scenario file's text; `source` names it in messages. Refused: malformed YAML,
/// a second YAML document, more than kMaxScenarioNodes nodes, an unknown key, a wrong type (a quoted
/// string where a number is required), a value outside its key's range, a list longer than its limit, a
/// robot name that is not a ROS 2 name token, and whatever ScenarioFile::validate() refuses.
[[nodiscard]] ScenarioFile parse_scenario_file(const std::string& text, const std::string& source);

/// Reads, parses and validates a scenario file. Only a regular file of at most kMaxScenarioFileBytes
/// is read: a device, a FIFO (never opened, so never blocks), a directory or a socket is refused.
[[nodiscard]] ScenarioFile load_scenario_file(const std::filesystem::path& file);

/// parse_scenario_file's Scenario, for what needs only the simulation (the output keys are read and
/// checked all the same: a file is refused or accepted whole).
[[nodiscard]] Scenario parse_scenario(const std::string& text, const std::string& source);

/// load_scenario_file's Scenario.
[[nodiscard]] Scenario load_scenario(const std::filesystem::path& file);

/// A ParameterError raised after loading (by planning, or a run's checks) as "file:line: key: message":
/// re-reads `file` (when it is a readable regular file within kMaxScenarioFileBytes) for the line that
/// sets error.field() or its nearest enclosing key; line 0 (no line in the message) when none is found.
[[nodiscard]] ScenarioError locate_error(const ParameterError& error, const std::filesystem::path& file);

/// The default scenario as a commented YAML file that parses back to ScenarioFile{}.
[[nodiscard]] std::string default_scenario_yaml();

/// The file's keys and values as nested JSON (angles in degrees under their `_deg` keys).
[[nodiscard]] nlohmann::json scenario_to_json(const ScenarioFile& file);

/// One documented key, for the table of docs/scenario-keys.md.
struct KeyDoc {
  std::string key;
  std::string default_value;
  std::string unit;
  std::string meaning;
  std::string range;  ///< the values the loader accepts ("[0.001, 100]", list lengths), "" for a choice
};
[[nodiscard]] std::vector<KeyDoc> scenario_keys();

/// The key table in Markdown, as `formation scenario --markdown` prints it and docs/scenario-keys.md holds it:
/// | key | default | unit | range | meaning |.
[[nodiscard]] std::string scenario_keys_markdown();

/// The key among `candidates` closest to `key` by edit distance, or "" when none is close.
[[nodiscard]] std::string nearest_key(const std::string& key, const std::vector<std::string>& candidates);

}  // namespace formation::io
