// Where a scenario's error is: the message "file:line: key: what", the line of a key or of its nearest
// enclosing key, a suggestion for a misspelt key.
#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "scenario_reader.hpp"

namespace formation::io {
namespace {

int line_for(const std::map<std::string, int>& lines, std::string key) {
  // The key itself, else the nearest enclosing key that the file sets.
  while (!key.empty()) {
    if (const auto found = lines.find(key); found != lines.end()) return found->second;
    // A list item ("leader.waypoints[1]") has no line of its own: the line of its first key.
    int first = 0;
    for (const auto& [recorded, line] : lines) {
      if (recorded.rfind(key + ".", 0) == 0 && (first == 0 || line < first)) first = line;
    }
    if (first > 0) return first;
    const auto cut = key.find_last_of(".[");
    if (cut == std::string::npos) break;
    key.resize(cut);
  }
  return 0;
}

}  // namespace

ScenarioError::ScenarioError(const std::string& source, int line, const std::string& key, const std::string& message)
    : std::runtime_error(source + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " +
                         (key.empty() ? std::string() : key + ": ") + message),
      line_(line),
      key_(key) {}

std::string nearest_key(const std::string& key, const std::vector<std::string>& candidates) {
  // Levenshtein distance; a suggestion is only useful when it is at most a third of the key away.
  const auto distance = [](const std::string& a, const std::string& b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
      std::size_t diagonal = row[0];
      row[0] = i;
      for (std::size_t j = 1; j <= b.size(); ++j) {
        const std::size_t above = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
        diagonal = above;
      }
    }
    return row[b.size()];
  };
  std::string best;
  std::size_t best_distance = std::max<std::size_t>(2, key.size() / 3) + 1;
  for (const std::string& candidate : candidates) {
    const std::size_t d = distance(key, candidate);
    if (d < best_distance) {
      best_distance = d;
      best = candidate;
    }
  }
  return best;
}

namespace detail {

// A ParameterError from validate() as the file's error, at the line of its key.
ScenarioError located(const ParameterError& error, const std::string& source, const std::map<std::string, int>& lines) {
  const std::string prefix = error.field() + ": ";
  const std::string what = error.what();
  return ScenarioError(source, line_for(lines, error.field()), error.field(),
                       what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what);
}

}  // namespace detail

ScenarioError locate_error(const ParameterError& error, const std::filesystem::path& file) {
  detail::Reader reader{file.string(), {}};
  try {
    const YAML::Node root = detail::load_document(detail::read_scenario_file(file), file.string());
    ScenarioFile ignored;
    if (!root.IsNull()) detail::walk(root, "", ignored, reader);
  } catch (const std::exception&) {
    // A file that no longer reads or parses: the lines recorded so far, possibly none.
  }
  return detail::located(error, file.string(), reader.lines);
}

}  // namespace formation::io
