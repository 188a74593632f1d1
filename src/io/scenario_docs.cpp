// The key docs made from the declarations: the commented default scenario file (`formation scenario`),
// the key table (scenario_keys()) and its Markdown (`formation scenario --markdown`).
#include <sstream>
#include <string>
#include <vector>

#include "scenario_reader.hpp"

namespace formation::io {

std::string default_scenario_yaml() {
  const ScenarioFile defaults;
  std::ostringstream out;
  out << "# formation scenario: every key is optional; the values below are the defaults.\n"
         "# Units are SI; angles are in degrees in keys ending in _deg. Frames follow REP 103.\n";
  std::vector<std::string> open;
  for (const detail::Field& field : detail::fields()) {
    std::vector<std::string> parts;
    std::stringstream key_stream(field.key.name);
    for (std::string part; std::getline(key_stream, part, '.');) parts.push_back(part);
    std::size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common]) ++common;
    if (common == 0 && !open.empty()) out << "\n";
    open.resize(common);
    for (std::size_t level = common; level + 1 < parts.size(); ++level) {
      out << std::string(2 * level, ' ') << parts[level] << ":\n";
      open.push_back(parts[level]);
    }
    std::string comment = field.key.unit;
    if (!field.key.doc.empty()) comment += (comment.empty() ? "" : "; ") + field.key.doc;
    out << std::string(2 * (parts.size() - 1), ' ') << parts.back() << ": " << field.show(defaults)
        << (comment.empty() ? "" : "  # " + comment) << "\n";
  }
  return out.str();
}

std::vector<KeyDoc> scenario_keys() {
  const ScenarioFile defaults;
  std::vector<KeyDoc> docs;
  for (const detail::Field& field : detail::fields()) {
    docs.push_back({field.key.name, field.show(defaults), field.key.unit, field.key.doc, field.key.table_range()});
  }
  return docs;
}

std::string scenario_keys_markdown() {
  // A '|' inside a cell (the choices' "cubic | hermite") would end the cell: it is escaped.
  const auto cell = [](const std::string& text) {
    std::string out;
    for (const char c : text) out += c == '|' ? std::string("\\|") : std::string(1, c);
    return out;
  };
  std::string out = "| key | default | unit | range | meaning |\n|---|---|---|---|---|\n";
  for (const KeyDoc& key : scenario_keys()) {
    out += "| `" + key.key + "` | `" + key.default_value + "` | " + cell(key.unit) + " | " + cell(key.range) + " | " +
           cell(key.meaning) + " |\n";
  }
  return out;
}

}  // namespace formation::io
