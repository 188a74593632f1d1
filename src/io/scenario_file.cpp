#include "formation/io/scenario_file.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include "formation/validation.hpp"

namespace formation::io {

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

namespace {

std::string number_text(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  std::string text(buffer, result.ptr);
  if (text.find_first_of(".en") == std::string::npos) text += ".0";
  return text;
}

int line_of(const YAML::Node& node) { return node.Mark().line >= 0 ? node.Mark().line + 1 : 0; }

struct Reader {
  std::string source;
  std::map<std::string, int> lines;

  [[noreturn]] void fail(const YAML::Node& node, const std::string& key, const std::string& message) const {
    throw ScenarioError(source, line_of(node), key, message);
  }

  double number(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "expected a number");
    try {
      return node.as<double>();
    } catch (const YAML::Exception&) {
      fail(node, key, "expected a number, got \"" + node.Scalar() + "\"");
    }
  }

  int integer(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "expected an integer");
    try {
      return node.as<int>();
    } catch (const YAML::Exception&) {
      fail(node, key, "expected an integer, got \"" + node.Scalar() + "\"");
    }
  }

  std::string text(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "expected a string");
    return node.Scalar();
  }

  /// Checks that a mapping has only `known` keys, recording each key's line under `prefix`.
  void check_keys(const YAML::Node& node, const std::string& prefix, const std::vector<std::string>& known) {
    if (!node.IsMap()) fail(node, prefix, "expected a mapping with keys " + join(known));
    for (const auto& entry : node) {
      const std::string name = entry.first.Scalar();
      lines[join_key(prefix, name)] = line_of(entry.first);
      if (std::find(known.begin(), known.end(), name) == known.end()) {
        const std::string suggestion = nearest_key(name, known);
        fail(entry.first, join_key(prefix, name),
             "unknown key" + (suggestion.empty() ? "; known keys: " + join(known)
                                                 : "; did you mean \"" + join_key(prefix, suggestion) + "\"?"));
      }
    }
  }

  static std::string join(const std::vector<std::string>& names) {
    std::string out;
    for (const std::string& name : names) out += (out.empty() ? "" : ", ") + name;
    return out;
  }
};

/// One scenario key: how to read it, show it in the default file and put it in JSON.
struct Field {
  std::string key;
  std::string unit;
  std::string meaning;
  std::function<void(const YAML::Node&, Scenario&, Reader&)> read;
  std::function<std::string(const Scenario&)> show;
  std::function<nlohmann::json(const Scenario&)> json;
};

template <class Access>
Field real(std::string key, std::string unit, std::string meaning, Access access) {
  return {key, std::move(unit), std::move(meaning),
          [key, access](const YAML::Node& node, Scenario& s, Reader& r) { access(s) = r.number(node, key); },
          [access](const Scenario& s) { Scenario copy = s; return number_text(access(copy)); },
          [access](const Scenario& s) { Scenario copy = s; return nlohmann::json(access(copy)); }};
}

template <class Access>
Field integer(std::string key, std::string unit, std::string meaning, Access access) {
  return {key, std::move(unit), std::move(meaning),
          [key, access](const YAML::Node& node, Scenario& s, Reader& r) { access(s) = r.integer(node, key); },
          [access](const Scenario& s) { Scenario copy = s; return std::to_string(access(copy)); },
          [access](const Scenario& s) { Scenario copy = s; return nlohmann::json(access(copy)); }};
}

template <class Access>
Field angle(std::string key, std::string meaning, Access access) {
  return {key, "deg", std::move(meaning),
          [key, access](const YAML::Node& node, Scenario& s, Reader& r) { access(s) = deg_to_rad(r.number(node, key)); },
          [access](const Scenario& s) { Scenario copy = s; return number_text(rad_to_deg(access(copy))); },
          [access](const Scenario& s) { Scenario copy = s; return nlohmann::json(rad_to_deg(access(copy))); }};
}

template <class Enum, class Access>
Field choice(std::string key, std::string meaning, std::vector<std::pair<std::string, Enum>> names, Access access) {
  std::string options;
  for (const auto& [name, value] : names) options += (options.empty() ? "" : " | ") + name;
  const auto name_of = [names](Enum value) {
    for (const auto& [name, candidate] : names) {
      if (candidate == value) return name;
    }
    return std::string("?");
  };
  return {key, options, std::move(meaning),
          [key, access, names](const YAML::Node& node, Scenario& s, Reader& r) {
            const std::string text = r.text(node, key);
            std::vector<std::string> known;
            for (const auto& [name, value] : names) {
              if (name == text) {
                access(s) = value;
                return;
              }
              known.push_back(name);
            }
            const std::string suggestion = nearest_key(text, known);
            r.fail(node, key, "\"" + text + "\" is not one of " + Reader::join(known) +
                                  (suggestion.empty() ? "" : "; did you mean \"" + suggestion + "\"?"));
          },
          [access, name_of](const Scenario& s) { Scenario copy = s; return name_of(access(copy)); },
          [access, name_of](const Scenario& s) { Scenario copy = s; return nlohmann::json(name_of(access(copy))); }};
}

Field followers_field() {
  const std::string key = "formation.followers";
  return {key, "list", "custom shape: [{name, x, y, leader}] offsets in m in the leader's frame (x forward, y left)",
          [key](const YAML::Node& node, Scenario& s, Reader& r) {
            if (!node.IsSequence()) r.fail(node, key, "expected a list of {name, x, y, leader}");
            s.formation.followers.clear();
            for (std::size_t i = 0; i < node.size(); ++i) {
              const std::string item = key + "[" + std::to_string(i) + "]";
              r.check_keys(node[i], item, {"name", "x", "y", "leader"});
              if (!node[i]["name"]) r.fail(node[i], item + ".name", "every follower needs a name");
              FollowerSpec follower;
              follower.name = r.text(node[i]["name"], item + ".name");
              if (node[i]["x"]) follower.offset.x() = r.number(node[i]["x"], item + ".x");
              if (node[i]["y"]) follower.offset.y() = r.number(node[i]["y"], item + ".y");
              if (node[i]["leader"]) follower.leader = r.text(node[i]["leader"], item + ".leader");
              s.formation.followers.push_back(follower);
            }
          },
          [](const Scenario& s) {
            std::string out = "[";
            for (const FollowerSpec& f : s.formation.followers) {
              out += (out.size() > 1 ? ", " : "") + std::string("{name: ") + f.name + ", x: " + number_text(f.offset.x()) +
                     ", y: " + number_text(f.offset.y()) + (f.leader == "leader" ? "" : ", leader: " + f.leader) + "}";
            }
            return out + "]";
          },
          [](const Scenario& s) {
            nlohmann::json list = nlohmann::json::array();
            for (const FollowerSpec& f : s.formation.followers) {
              list.push_back({{"name", f.name}, {"x", f.offset.x()}, {"y", f.offset.y()}, {"leader", f.leader}});
            }
            return list;
          }};
}

const std::vector<Field>& fields() {
  static const std::vector<Field> table = [] {
    std::vector<Field> f;
    f.push_back(real("leader.start.x", "m", "leader's start position", [](Scenario& s) -> double& { return s.leader.start.x; }));
    f.push_back(real("leader.start.y", "m", "", [](Scenario& s) -> double& { return s.leader.start.y; }));
    f.push_back(angle("leader.start.heading_deg", "θ1, counter-clockwise from +x", [](Scenario& s) -> double& { return s.leader.start.heading; }));
    f.push_back(real("leader.goal.x", "m", "leader's goal position", [](Scenario& s) -> double& { return s.leader.goal.x; }));
    f.push_back(real("leader.goal.y", "m", "", [](Scenario& s) -> double& { return s.leader.goal.y; }));
    f.push_back(angle("leader.goal.heading_deg", "θ2", [](Scenario& s) -> double& { return s.leader.goal.heading; }));
    f.push_back(choice<PathKind>("leader.path", "path between the poses (cubic: the paper's y(x), eq 1-2)",
                                 {{"cubic", PathKind::cubic}, {"hermite", PathKind::hermite}, {"quintic", PathKind::quintic}},
                                 [](Scenario& s) -> PathKind& { return s.leader.path; }));
    f.push_back(real("leader.max_speed", "m/s", "V_max of the trapezoidal profile", [](Scenario& s) -> double& { return s.leader.max_speed; }));
    f.push_back(real("leader.max_accel", "m/s^2", "a_max of the trapezoidal profile", [](Scenario& s) -> double& { return s.leader.max_accel; }));
    f.push_back(real("robot.wheel_base", "m", "l, distance between the wheels", [](Scenario& s) -> double& { return s.robot.wheel_base; }));
    f.push_back(real("robot.max_wheel_speed", "m/s", "limit of every wheel", [](Scenario& s) -> double& { return s.robot.max_wheel_speed; }));
    f.push_back(choice<FormationShape>(
        "formation.shape", "formation shape (custom: the followers list)",
        {{"triangle", FormationShape::triangle}, {"line", FormationShape::line}, {"column", FormationShape::column},
         {"wedge", FormationShape::wedge}, {"diamond", FormationShape::diamond}, {"grid", FormationShape::grid},
         {"custom", FormationShape::custom}},
        [](Scenario& s) -> FormationShape& { return s.formation.shape; }));
    f.push_back(real("formation.side", "m", "d, side of the triangle (eq 18, 20) and the diamond", [](Scenario& s) -> double& { return s.formation.side; }));
    f.push_back(real("formation.spacing", "m", "distance between neighbours: line, column, wedge, grid", [](Scenario& s) -> double& { return s.formation.spacing; }));
    f.push_back(integer("formation.count", "", "number of followers: line, column, wedge, grid", [](Scenario& s) -> int& { return s.formation.count; }));
    f.push_back(integer("formation.columns", "", "robots per row: grid", [](Scenario& s) -> int& { return s.formation.columns; }));
    f.push_back(followers_field());
    f.push_back(real("sim.dt", "s", "sampling and control step", [](Scenario& s) -> double& { return s.sim.dt; }));
    return f;
  }();
  return table;
}

const Field* find_field(const std::string& key) {
  for (const Field& field : fields()) {
    if (field.key == key) return &field;
  }
  return nullptr;
}

// The names directly below `prefix` in the key table, in table order.
std::vector<std::string> children_of(const std::string& prefix) {
  std::vector<std::string> names;
  const std::string head = prefix.empty() ? "" : prefix + ".";
  for (const Field& field : fields()) {
    if (field.key.rfind(head, 0) != 0) continue;
    const std::string rest = field.key.substr(head.size());
    const std::string name = rest.substr(0, rest.find('.'));
    if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
  }
  return names;
}

void walk(const YAML::Node& node, const std::string& prefix, Scenario& scenario, Reader& reader) {
  const std::vector<std::string> known = children_of(prefix);
  reader.check_keys(node, prefix, known);
  for (const auto& entry : node) {
    const std::string key = join_key(prefix, entry.first.Scalar());
    if (const Field* field = find_field(key)) {
      field->read(entry.second, scenario, reader);
    } else if (!entry.second.IsNull()) {
      walk(entry.second, key, scenario, reader);
    }
  }
}

int line_for(const std::map<std::string, int>& lines, std::string key) {
  // The key itself, else the nearest enclosing key that the file sets.
  while (!key.empty()) {
    if (const auto found = lines.find(key); found != lines.end()) return found->second;
    const auto cut = key.find_last_of(".[");
    if (cut == std::string::npos) break;
    key.resize(cut);
  }
  return 0;
}

}  // namespace

Scenario parse_scenario(const std::string& text, const std::string& source) {
  Reader reader{source, {}};
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& error) {
    throw ScenarioError(source, error.mark.line + 1, "", "malformed YAML: " + error.msg);
  }
  Scenario scenario;
  if (!root.IsNull()) walk(root, "", scenario, reader);
  // A list of followers means a custom shape unless the file names another shape, which is a conflict.
  if (!scenario.formation.followers.empty()) {
    if (!reader.lines.contains("formation.shape")) {
      scenario.formation.shape = FormationShape::custom;
    } else if (scenario.formation.shape != FormationShape::custom) {
      throw ScenarioError(source, reader.lines["formation.followers"], "formation.followers",
                          "a list of followers needs formation.shape: custom, not " + to_string(scenario.formation.shape));
    }
  }
  try {
    scenario.validate();
  } catch (const ParameterError& error) {
    const std::string prefix = error.field() + ": ";
    const std::string what = error.what();
    throw ScenarioError(source, line_for(reader.lines, error.field()), error.field(),
                        what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what);
  }
  return scenario;
}

Scenario load_scenario(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw ScenarioError(file.string(), 0, "", "cannot open the scenario file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_scenario(buffer.str(), file.string());
}

std::string default_scenario_yaml() {
  const Scenario defaults;
  std::ostringstream out;
  out << "# formation scenario: every key is optional; the values below are the defaults.\n"
         "# Units are SI; angles are in degrees in keys ending in _deg. Frames follow REP 103.\n";
  std::vector<std::string> open;
  for (const Field& field : fields()) {
    std::vector<std::string> parts;
    std::stringstream key_stream(field.key);
    for (std::string part; std::getline(key_stream, part, '.');) parts.push_back(part);
    std::size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common]) ++common;
    if (common == 0 && !open.empty()) out << "\n";
    open.resize(common);
    for (std::size_t level = common; level + 1 < parts.size(); ++level) {
      out << std::string(2 * level, ' ') << parts[level] << ":\n";
      open.push_back(parts[level]);
    }
    std::string comment = field.unit;
    if (!field.meaning.empty()) comment += (comment.empty() ? "" : "; ") + field.meaning;
    out << std::string(2 * (parts.size() - 1), ' ') << parts.back() << ": " << field.show(defaults)
        << (comment.empty() ? "" : "  # " + comment) << "\n";
  }
  return out.str();
}

nlohmann::json scenario_to_json(const Scenario& scenario) {
  nlohmann::json root = nlohmann::json::object();
  for (const Field& field : fields()) root[nlohmann::json::json_pointer("/" + [&] {
                                         std::string pointer = field.key;
                                         std::replace(pointer.begin(), pointer.end(), '.', '/');
                                         return pointer;
                                       }())] = field.json(scenario);
  return root;
}

std::vector<KeyDoc> scenario_keys() {
  const Scenario defaults;
  std::vector<KeyDoc> docs;
  for (const Field& field : fields()) docs.push_back({field.key, field.show(defaults), field.unit, field.meaning});
  return docs;
}

}  // namespace formation::io
