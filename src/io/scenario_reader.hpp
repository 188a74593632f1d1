#pragma once
// The scenario loader's parts, private to io: the Reader of YAML values, the key table built from the
// declarations (ScenarioFile::keys()), the file-safety read and the error location.

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "formation/core/parameters.hpp"
#include "formation/io/scenario_file.hpp"

namespace formation::io::detail {

/// A number as the default file prints it: the shortest text that reads back the same, with ".0" on integers.
[[nodiscard]] std::string number_text(double value);

/// Degrees rounded to 1e-9 so that 30° prints as 30 and not as the radian round trip's 29.999999999999996.
[[nodiscard]] std::string degrees_text(double radians);

/// User text inside a message, quoted, escaped and cut to one clean line.
[[nodiscard]] std::string shown(const std::string& text);

[[nodiscard]] int line_of(const YAML::Node& node);

/// Reads YAML values as the keys' types, refusing with "file:line: key: what" and recording the line of
/// every key it checks.
struct Reader {
  std::string source;
  std::map<std::string, int> lines;

  [[noreturn]] void fail(const YAML::Node& node, const std::string& key, const std::string& message) const;
  /// A quoted scalar ("1.0", '3') or one tagged !!str is a string in YAML, whatever it spells: yaml-cpp
  /// would convert it to a number all the same, so it is refused where a number is required.
  void require_unquoted(const YAML::Node& node, const std::string& key, const std::string& what) const;
  [[nodiscard]] double number(const YAML::Node& node, const std::string& key) const;
  /// A number within `range`, in `unit`.
  [[nodiscard]] double number(const YAML::Node& node, const std::string& key, const Range& range,
                              const std::string& unit) const;
  [[nodiscard]] int integer(const YAML::Node& node, const std::string& key) const;
  [[nodiscard]] int integer(const YAML::Node& node, const std::string& key, const Range& range) const;
  [[nodiscard]] std::string text(const YAML::Node& node, const std::string& key) const;
  /// A robot's name (a follower's, its leader's, a push's robot).
  [[nodiscard]] std::string robot_name(const YAML::Node& node, const std::string& key) const;
  /// The length of a list, refused beyond `limit`.
  void require_length(const YAML::Node& node, const std::string& key, std::size_t limit) const;
  /// Checks that a mapping has only `known` keys, recording each key's line under `prefix`.
  void check_keys(const YAML::Node& node, const std::string& prefix, const std::vector<std::string>& known);

  [[nodiscard]] static std::string join(const std::vector<std::string>& names);
};

/// One scenario key as the file sees it: how to read it, show it in the default file and put it in JSON,
/// from its declaration.
struct Field {
  Key<ScenarioFile> key;
  std::function<void(const YAML::Node&, ScenarioFile&, Reader&)> read;
  std::function<std::string(const ScenarioFile&)> show;  ///< YAML text of the value (flow style for lists)
};

/// Every key of a scenario file, in ScenarioFile::keys() order.
[[nodiscard]] const std::vector<Field>& fields();

/// Reads `node`, the mapping under `prefix`, into `file` (every key checked, every line recorded).
void walk(const YAML::Node& node, const std::string& prefix, ScenarioFile& file, Reader& reader);

/// The text of a scenario file: a regular file of at most kMaxScenarioFileBytes, never blocking.
[[nodiscard]] std::string read_scenario_file(const std::filesystem::path& file);

/// The file's one document, after a streaming census of its nodes and documents.
[[nodiscard]] YAML::Node load_document(const std::string& text, const std::string& source);

/// A ParameterError from validate() as the file's error, at the line of its key.
[[nodiscard]] ScenarioError located(const ParameterError& error, const std::string& source,
                                    const std::map<std::string, int>& lines);

}  // namespace formation::io::detail
