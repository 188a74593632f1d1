// Scenario files in: the file's keys (the Scenario's and the output keys), parse_scenario_file and
// load_scenario_file, the reading of the declared keys then the file's validate().
#include "formation/io/scenario_file.hpp"

#include <algorithm>
#include <string>

#include "formation/core/validation.hpp"
#include "scenario_reader.hpp"

namespace formation::io {

const std::vector<Key<ScenarioFile>>& ScenarioFile::keys() {
  using F = ScenarioFile;
  static const std::vector<Key<F>> keys = [] {
    std::vector<Key<F>> k;
    append_keys(k, "", Scenario::keys(), &F::scenario);
    // The file keeps the output keys after the sim keys.
    const auto last_sim =
        std::find_if(k.rbegin(), k.rend(), [](const Key<F>& key) { return key.name.rfind("sim.", 0) == 0; });
    std::vector<Key<F>> output;
    append_keys(output, "output", OutputParams::keys(), &F::output);
    k.insert(last_sim.base(), output.begin(), output.end());
    return k;
  }();
  return keys;
}

void ScenarioFile::validate() const {
  scenario.validate();
  output.validate("output");
  output.validate_for(scenario, "output");
}

ScenarioFile parse_scenario_file(const std::string& text, const std::string& source) {
  detail::Reader reader{source, {}};
  const YAML::Node root = detail::load_document(text, source);
  ScenarioFile file;
  if (!root.IsNull()) detail::walk(root, "", file, reader);
  // A list of followers means a custom shape unless the file names another shape, which is a conflict.
  FormationParams& formation = file.scenario.formation;
  if (!formation.followers.empty()) {
    if (!reader.lines.contains("formation.shape")) {
      formation.shape = FormationShape::custom;
    } else if (formation.shape != FormationShape::custom) {
      throw ScenarioError(source, reader.lines["formation.followers"], "formation.followers",
                          "a list of followers needs formation.shape: custom, not " + to_string(formation.shape));
    }
  }
  try {
    file.validate();
  } catch (const ParameterError& error) {
    throw detail::located(error, source, reader.lines);
  }
  return file;
}

ScenarioFile load_scenario_file(const std::filesystem::path& file) {
  return parse_scenario_file(detail::read_scenario_file(file), file.string());
}

Scenario parse_scenario(const std::string& text, const std::string& source) {
  return parse_scenario_file(text, source).scenario;
}

Scenario load_scenario(const std::filesystem::path& file) { return load_scenario_file(file).scenario; }

}  // namespace formation::io
