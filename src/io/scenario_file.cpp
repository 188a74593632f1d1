// Scenario files in: parse_scenario and load_scenario, the reading of the declared keys then the scenario's validate().
#include "formation/io/scenario_file.hpp"

#include <string>

#include "formation/core/validation.hpp"
#include "scenario_reader.hpp"

namespace formation::io {

Scenario parse_scenario(const std::string& text, const std::string& source) {
  detail::Reader reader{source, {}};
  const YAML::Node root = detail::load_document(text, source);
  Scenario scenario;
  if (!root.IsNull()) detail::walk(root, "", scenario, reader);
  // A list of followers means a custom shape unless the file names another shape, which is a conflict.
  if (!scenario.formation.followers.empty()) {
    if (!reader.lines.contains("formation.shape")) {
      scenario.formation.shape = FormationShape::custom;
    } else if (scenario.formation.shape != FormationShape::custom) {
      throw ScenarioError(
          source, reader.lines["formation.followers"], "formation.followers",
          "a list of followers needs formation.shape: custom, not " + to_string(scenario.formation.shape));
    }
  }
  try {
    scenario.validate();
  } catch (const ParameterError& error) {
    throw detail::located(error, source, reader.lines);
  }
  return scenario;
}

Scenario load_scenario(const std::filesystem::path& file) {
  return parse_scenario(detail::read_scenario_file(file), file.string());
}

}  // namespace formation::io
