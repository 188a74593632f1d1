// The scenario file's key table: one Field per declared key (ScenarioFile::keys()), read and shown by its
// kind; the list keys' items are read here, their limits come from the declarations.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/planning/reshape.hpp"
#include "scenario_reader.hpp"

namespace formation::io::detail {
namespace {

using ReadList = std::function<void(const YAML::Node&, const Key<ScenarioFile>&, ScenarioFile&, Reader&)>;
using ShowList = std::function<std::string(const ScenarioFile&)>;

/// A list of small mappings: `item_keys` are the keys each item may have, `read_item` reads one checked
/// item, `show_item` prints one in YAML flow style.
template <class Element, class Access, class ReadItem, class ShowItem>
std::pair<ReadList, ShowList> items(std::vector<std::string> item_keys, Access access, ReadItem read_item,
                                    ShowItem show_item) {
  return {[=](const YAML::Node& node, const Key<ScenarioFile>& declared, ScenarioFile& s, Reader& r) {
            const std::string& key = declared.name;
            if (node.IsNull()) {
              access(s).clear();
              return;
            }
            if (!node.IsSequence()) r.fail(node, key, "expected a list");
            r.require_length(node, key, declared.max_items);
            std::vector<Element> read;
            for (std::size_t i = 0; i < node.size(); ++i) {
              const std::string item = key + "[" + std::to_string(i) + "]";
              if (!item_keys.empty()) r.check_keys(node[i], item, item_keys);
              read.push_back(read_item(node[i], item, r));
            }
            access(s) = std::move(read);
          },
          [=](const ScenarioFile& s) {
            ScenarioFile& copy = const_cast<ScenarioFile&>(s);  // access only reads here
            std::string out = "[";
            for (const Element& element : access(copy)) out += (out.size() > 1 ? ", " : "") + show_item(element);
            return out + "]";
          }};
}

// One obstacle: {circle: {x, y, radius}} or {polygon: [[x, y], ...]}, with an optional name.
Obstacle read_obstacle(const YAML::Node& item, const std::string& key, Reader& r) {
  Obstacle obstacle;
  if (item["name"]) {
    obstacle.name = r.text(item["name"], key + ".name");
    if (!is_robot_name(obstacle.name)) {
      r.fail(item["name"], key + ".name",
             shown(obstacle.name) +
                 " is not a name: an obstacle's name, like a robot's, is a letter, then letters, digits or '_', at "
                 "most 64 characters");
    }
  }
  const YAML::Node circle = item["circle"];
  const YAML::Node polygon = item["polygon"];
  if (circle && polygon) r.fail(item, key, "an obstacle is a circle or a polygon, not both");
  if (circle) {
    const std::string at = key + ".circle";
    r.check_keys(circle, at, {"x", "y", "radius"});
    if (!circle["x"] || !circle["y"] || !circle["radius"]) r.fail(circle, at, "a circle needs x, y and radius");
    obstacle = Obstacle::circle(
        {r.number(circle["x"], at + ".x", kCoordinate, "m"), r.number(circle["y"], at + ".y", kCoordinate, "m")},
        r.number(circle["radius"], at + ".radius", kObstacleRadius, "m"), obstacle.name);
    return obstacle;
  }
  if (!polygon) r.fail(item, key, "every obstacle needs a circle: {x, y, radius} or a polygon: [[x, y], ...]");
  const std::string at = key + ".polygon";
  if (!polygon.IsSequence()) r.fail(polygon, at, "expected a list of [x, y] vertices in m");
  r.require_length(polygon, at, kMaxPolygonVertices);
  std::vector<Eigen::Vector2d> vertices;
  for (std::size_t j = 0; j < polygon.size(); ++j) {
    const std::string vertex = at + "[" + std::to_string(j) + "]";
    const YAML::Node v = polygon[j];
    if (!v.IsSequence() || v.size() != 2) r.fail(v, vertex, "expected [x, y] in m");
    vertices.emplace_back(r.number(v[0], vertex + "[0]", kCoordinate, "m"),
                          r.number(v[1], vertex + "[1]", kCoordinate, "m"));
  }
  if (vertices.size() < 3) {
    r.fail(polygon, at, std::to_string(vertices.size()) + " vertices given, a polygon needs at least 3");
  }
  return Obstacle::polygon(std::move(vertices), obstacle.name);
}

std::string show_obstacle(const Obstacle& o) {
  std::string out = "{";
  if (o.shape == ObstacleShape::circle) {
    out += "circle: {x: " + number_text(o.center.x()) + ", y: " + number_text(o.center.y()) +
           ", radius: " + number_text(o.radius) + "}";
  } else {
    out += "polygon: [";
    for (std::size_t j = 0; j < o.vertices.size(); ++j) {
      out += (j == 0 ? "[" : ", [") + number_text(o.vertices[j].x()) + ", " + number_text(o.vertices[j].y()) + "]";
    }
    out += "]";
  }
  return out + (o.name.empty() ? "" : ", name: " + o.name) + "}";
}

// A shape of formation.transitions or formation.narrow: formation, column, line, or [[x, y], ...] in m.
ShapeSpec read_shape(const YAML::Node& node, const std::string& key, Reader& r, bool allow_formation) {
  ShapeSpec shape;
  const std::string named = allow_formation ? "formation, column, line" : "column, line";
  if (node.IsScalar()) {
    const std::string text = r.text(node, key);
    if (text == "column") return {ShapeSpec::Kind::column, {}};
    if (text == "line") return {ShapeSpec::Kind::line, {}};
    if (text == "formation" && allow_formation) return {ShapeSpec::Kind::formation, {}};
    r.fail(node, key, shown(text) + " is not a shape: " + named + " or a list of [x, y] places in m");
  }
  if (!node.IsSequence()) r.fail(node, key, "expected " + named + " or a list of [x, y] places in m");
  r.require_length(node, key, kMaxReshapeFollowers);
  shape.kind = ShapeSpec::Kind::listed;
  for (std::size_t j = 0; j < node.size(); ++j) {
    const std::string place = key + "[" + std::to_string(j) + "]";
    const YAML::Node v = node[j];
    if (!v.IsSequence() || v.size() != 2) r.fail(v, place, "expected [x, y] in m");
    shape.places.emplace_back(r.number(v[0], place + "[0]", kOffset, "m"), r.number(v[1], place + "[1]", kOffset, "m"));
  }
  if (shape.places.empty()) r.fail(node, key, "a listed shape needs at least one place");
  return shape;
}

std::string show_shape(const ShapeSpec& shape) {
  if (shape.kind != ShapeSpec::Kind::listed) return shape_name(shape);
  std::string out = "[";
  for (std::size_t j = 0; j < shape.places.size(); ++j) {
    out += (j == 0 ? "[" : ", [") + number_text(shape.places[j].x()) + ", " + number_text(shape.places[j].y()) + "]";
  }
  return out + "]";
}

// A corner of the arena: null (no arena) or [x, y] in m.
template <class Access>
std::pair<ReadList, ShowList> corner_list(Access access) {
  return {[=](const YAML::Node& node, const Key<ScenarioFile>& declared, ScenarioFile& s, Reader& r) {
            const std::string& key = declared.name;
            if (node.IsNull()) {
              access(s).clear();
              return;
            }
            if (!node.IsSequence()) r.fail(node, key, "expected [x, y] in m, or null");
            r.require_length(node, key, declared.max_items);
            if (node.size() != 2) r.fail(node, key, "expected [x, y] in m, or null");
            access(s) = {r.number(node[0], key + "[0]", kCoordinate, "m"),
                         r.number(node[1], key + "[1]", kCoordinate, "m")};
          },
          [=](const ScenarioFile& s) {
            const std::vector<double>& corner = access(const_cast<ScenarioFile&>(s));  // access only reads here
            if (corner.size() != 2) return std::string("null");
            return "[" + number_text(corner[0]) + ", " + number_text(corner[1]) + "]";
          }};
}

// How each list key's items are read and shown, by key.
const std::map<std::string, std::pair<ReadList, ShowList>>& list_readers() {
  static const std::map<std::string, std::pair<ReadList, ShowList>> readers{
      {"leader.waypoints",
       items<Waypoint>(
           {"x", "y", "heading_deg"},
           [](ScenarioFile& s) -> std::vector<Waypoint>& { return s.scenario.leader.waypoints; },
           [](const YAML::Node& item, const std::string& key, Reader& r) {
             Waypoint w;
             if (!item["x"] || !item["y"]) r.fail(item, key, "every waypoint needs x and y");
             w.x = r.number(item["x"], key + ".x", kCoordinate, "m");
             w.y = r.number(item["y"], key + ".y", kCoordinate, "m");
             if (item["heading_deg"])
               w.heading = deg_to_rad(r.number(item["heading_deg"], key + ".heading_deg", kHeading, "deg"));
             return w;
           },
           [](const Waypoint& w) {
             return "{x: " + number_text(w.x) + ", y: " + number_text(w.y) +
                    (w.heading ? ", heading_deg: " + degrees_text(*w.heading) : std::string()) + "}";
           })},
      {"formation.followers",
       {[](const YAML::Node& node, const Key<ScenarioFile>& declared, ScenarioFile& s, Reader& r) {
          const std::string& key = declared.name;
          if (!node.IsSequence()) r.fail(node, key, "expected a list of {name, x, y, leader}");
          r.require_length(node, key, declared.max_items);
          s.scenario.formation.followers.clear();
          for (std::size_t i = 0; i < node.size(); ++i) {
            const std::string item = key + "[" + std::to_string(i) + "]";
            r.check_keys(node[i], item, {"name", "x", "y", "leader"});
            if (!node[i]["name"]) r.fail(node[i], item + ".name", "every follower needs a name");
            FollowerSpec follower;
            follower.name = r.robot_name(node[i]["name"], item + ".name");
            if (node[i]["x"]) follower.offset.x() = r.number(node[i]["x"], item + ".x", kOffset, "m");
            if (node[i]["y"]) follower.offset.y() = r.number(node[i]["y"], item + ".y", kOffset, "m");
            if (node[i]["leader"]) follower.parent = r.robot_name(node[i]["leader"], item + ".leader");
            s.scenario.formation.followers.push_back(follower);
          }
        },
        [](const ScenarioFile& s) {
          std::string out = "[";
          for (const FollowerSpec& f : s.scenario.formation.followers) {
            out += (out.size() > 1 ? ", " : "") + std::string("{name: ") + f.name +
                   ", x: " + number_text(f.offset.x()) + ", y: " + number_text(f.offset.y()) +
                   (f.parent == kLeaderName ? "" : ", leader: " + f.parent) + "}";
          }
          return out + "]";
        }}},
      {"formation.transitions",
       items<TransitionSpec>(
           {"at_s", "at_waypoint", "shape"},
           [](ScenarioFile& s) -> std::vector<TransitionSpec>& { return s.scenario.formation.transitions; },
           [](const YAML::Node& item, const std::string& key, Reader& r) {
             TransitionSpec transition;
             if (item["at_s"] && item["at_waypoint"]) r.fail(item, key, "give at_s or at_waypoint, not both");
             if (item["at_s"])
               transition.at_s = r.number(item["at_s"], key + ".at_s", bounds(0.0, kCoordinate.max), "m");
             if (item["at_waypoint"]) {
               const int waypoint = r.integer(item["at_waypoint"], key + ".at_waypoint", bounds(0.0, 1e6));
               transition.at_waypoint = static_cast<std::size_t>(waypoint);
             }
             if (!transition.at_s && !transition.at_waypoint) {
               r.fail(item, key, "every transition needs at_s (m along the leader's path) or at_waypoint");
             }
             if (!item["shape"]) r.fail(item, key + ".shape", "every transition needs a shape");
             transition.shape = read_shape(item["shape"], key + ".shape", r, true);
             return transition;
           },
           [](const TransitionSpec& t) {
             return "{" + (t.at_s ? "at_s: " + number_text(*t.at_s) : "at_waypoint: " + std::to_string(*t.at_waypoint)) +
                    ", shape: " + show_shape(t.shape) + "}";
           })},
      {"formation.narrow",
       {[](const YAML::Node& node, const Key<ScenarioFile>& declared, ScenarioFile& s, Reader& r) {
          s.scenario.formation.narrow = read_shape(node, declared.name, r, false);
        },
        [](const ScenarioFile& s) { return show_shape(s.scenario.formation.narrow); }}},
      {"output.robots",
       {[](const YAML::Node& node, const Key<ScenarioFile>& declared, ScenarioFile& s, Reader& r) {
          const std::string& key = declared.name;
          if (node.IsScalar() && node.Scalar() == "all") {
            s.output.robots.clear();
            return;
          }
          if (!node.IsSequence()) r.fail(node, key, "expected all or a list of robot names");
          r.require_length(node, key, declared.max_items);
          s.output.robots.clear();
          for (std::size_t i = 0; i < node.size(); ++i) {
            s.output.robots.push_back(r.robot_name(node[i], key + "[" + std::to_string(i) + "]"));
          }
        },
        [](const ScenarioFile& s) {
          if (s.output.robots.empty()) return std::string("all");
          std::string out = "[";
          for (const std::string& name : s.output.robots) out += (out.size() > 1 ? ", " : "") + name;
          return out + "]";
        }}},
      {"uwb.anchors",
       items<Eigen::Vector3d>(
           {}, [](ScenarioFile& s) -> std::vector<Eigen::Vector3d>& { return s.scenario.uwb.anchors; },
           [](const YAML::Node& item, const std::string& key, Reader& r) {
             if (!item.IsSequence() || item.size() != 3) r.fail(item, key, "expected [x, y, z] in m");
             const Eigen::Vector3d anchor(r.number(item[0], key + "[0]"), r.number(item[1], key + "[1]"),
                                          r.number(item[2], key + "[2]"));
             // A point with a NaN or an infinity is refused whole by UwbParams::validate ("is not a finite point").
             if (anchor.allFinite()) {
               for (int i = 0; i < 3; ++i)
                 static_cast<void>(r.number(item[i], key + "[" + std::to_string(i) + "]", kCoordinate, "m"));
             }
             return anchor;
           },
           [](const Eigen::Vector3d& a) {
             return "[" + number_text(a.x()) + ", " + number_text(a.y()) + ", " + number_text(a.z()) + "]";
           })},
      {"uwb.anchor_bias",
       items<double>(
           {}, [](ScenarioFile& s) -> std::vector<double>& { return s.scenario.uwb.anchor_bias; },
           [](const YAML::Node& item, const std::string& key, Reader& r) { return r.number(item, key, kOffset, "m"); },
           [](const double& b) { return number_text(b); })},
      {"uwb.tags", items<Eigen::Vector3d>(
                       {}, [](ScenarioFile& s) -> std::vector<Eigen::Vector3d>& { return s.scenario.uwb.tags; },
                       [](const YAML::Node& item, const std::string& key, Reader& r) {
                         if (!item.IsSequence() || item.size() != 3) r.fail(item, key, "expected [x, y, z] in m");
                         return Eigen::Vector3d(r.number(item[0], key + "[0]", kOffset, "m"),
                                                r.number(item[1], key + "[1]", kOffset, "m"),
                                                r.number(item[2], key + "[2]", kOffset, "m"));
                       },
                       [](const Eigen::Vector3d& a) {
                         return "[" + number_text(a.x()) + ", " + number_text(a.y()) + ", " + number_text(a.z()) + "]";
                       })},
      {"faults.pushes",
       items<PushFault>(
           {"robot", "time", "dx", "dy"},
           [](ScenarioFile& s) -> std::vector<PushFault>& { return s.scenario.faults.pushes; },
           [](const YAML::Node& item, const std::string& key, Reader& r) {
             PushFault push;
             if (!item["robot"]) r.fail(item, key + ".robot", "every push names a robot");
             push.robot = r.robot_name(item["robot"], key + ".robot");
             if (item["time"]) push.time = r.number(item["time"], key + ".time", kFaultTime, "s");
             if (item["dx"]) push.displacement.x() = r.number(item["dx"], key + ".dx", kOffset, "m");
             if (item["dy"]) push.displacement.y() = r.number(item["dy"], key + ".dy", kOffset, "m");
             return push;
           },
           [](const PushFault& p) {
             return "{robot: " + p.robot + ", time: " + number_text(p.time) +
                    ", dx: " + number_text(p.displacement.x()) + ", dy: " + number_text(p.displacement.y()) + "}";
           })},
      {"faults.silences",
       items<SilenceFault>(
           {"robot", "time"}, [](ScenarioFile& s) -> std::vector<SilenceFault>& { return s.scenario.faults.silences; },
           [](const YAML::Node& item, const std::string& key, Reader& r) {
             SilenceFault silence;
             if (!item["robot"]) r.fail(item, key + ".robot", "every silence names a robot");
             silence.robot = r.robot_name(item["robot"], key + ".robot");
             if (item["time"]) silence.time = r.number(item["time"], key + ".time", kFaultTime, "s");
             return silence;
           },
           [](const SilenceFault& f) { return "{robot: " + f.robot + ", time: " + number_text(f.time) + "}"; })},
      {"faults.anchor_failures",
       items<AnchorFailure>(
           {"anchor", "time"},
           [](ScenarioFile& s) -> std::vector<AnchorFailure>& { return s.scenario.faults.anchor_failures; },
           [](const YAML::Node& item, const std::string& key, Reader& r) {
             AnchorFailure failure;
             if (!item["anchor"]) r.fail(item, key + ".anchor", "every anchor failure names an anchor index");
             const int anchor = r.integer(item["anchor"], key + ".anchor");
             if (anchor < 0) r.fail(item["anchor"], key + ".anchor", std::to_string(anchor) + " must be at least 0");
             failure.anchor = static_cast<std::size_t>(anchor);
             if (item["time"]) failure.time = r.number(item["time"], key + ".time", kFaultTime, "s");
             return failure;
           },
           [](const AnchorFailure& a) {
             return "{anchor: " + std::to_string(a.anchor) + ", time: " + number_text(a.time) + "}";
           })},
      {"faults.outliers",
       items<OutlierBurst>(
           {"start", "end", "probability"},
           [](ScenarioFile& s) -> std::vector<OutlierBurst>& { return s.scenario.faults.outliers; },
           [](const YAML::Node& item, const std::string& key, Reader& r) {
             OutlierBurst burst;
             if (item["start"]) burst.start = r.number(item["start"], key + ".start", kFaultTime, "s");
             if (item["end"]) burst.end = r.number(item["end"], key + ".end", kFaultTime, "s");
             if (item["probability"])
               burst.probability = r.number(item["probability"], key + ".probability", kProbability, "");
             return burst;
           },
           [](const OutlierBurst& b) {
             return "{start: " + number_text(b.start) + ", end: " + number_text(b.end) +
                    ", probability: " + number_text(b.probability) + "}";
           })},
      {"obstacles", items<Obstacle>(
                        {"name", "circle", "polygon"},
                        [](ScenarioFile& s) -> std::vector<Obstacle>& { return s.scenario.obstacles.obstacles; },
                        read_obstacle, show_obstacle)},
      {"arena.min",
       corner_list([](ScenarioFile& s) -> std::vector<double>& { return s.scenario.obstacles.arena_min; })},
      {"arena.max",
       corner_list([](ScenarioFile& s) -> std::vector<double>& { return s.scenario.obstacles.arena_max; })},
  };
  return readers;
}

Field choice_field(const Key<ScenarioFile>& declared) {
  return {declared,
          [declared](const YAML::Node& node, ScenarioFile& s, Reader& r) {
            const std::string text = r.text(node, declared.name);
            for (std::size_t i = 0; i < declared.choices.size(); ++i) {
              if (declared.choices[i] == text) {
                declared.set_choice(s, i);
                return;
              }
            }
            const std::string suggestion = nearest_key(text, declared.choices);
            r.fail(node, declared.name,
                   shown(text) + " is not one of " + Reader::join(declared.choices) +
                       (suggestion.empty() ? "" : "; did you mean \"" + suggestion + "\"?"));
          },
          [declared](const ScenarioFile& s) {
            const std::size_t i = declared.choice_index(s);
            return i < declared.choices.size() ? declared.choices[i] : std::string("?");
          }};
}

Field seed_field(const Key<ScenarioFile>& declared) {
  return {declared,
          [declared](const YAML::Node& node, ScenarioFile& s, Reader& r) {
            const std::string& key = declared.name;
            if (!node.IsScalar()) r.fail(node, key, "expected a non-negative integer");
            r.require_unquoted(node, key, "a non-negative integer");
            try {
              if (node.Scalar().find('-') != std::string::npos) throw YAML::BadConversion(node.Mark());
              declared.seed(s) = node.as<std::uint64_t>();
            } catch (const YAML::Exception&) {
              r.fail(node, key, "expected a non-negative integer, got " + shown(node.Scalar()));
            }
          },
          [declared](const ScenarioFile& s) { return std::to_string(declared.seed(const_cast<ScenarioFile&>(s))); }};
}

// The Field of a declared key, by its kind; the accessors only read in `show`.
Field field_of(const Key<ScenarioFile>& declared) {
  const std::string& key = declared.name;
  switch (declared.kind) {
    case KeyKind::real:
      return {declared,
              [declared](const YAML::Node& node, ScenarioFile& s, Reader& r) {
                declared.real(s) = r.number(node, declared.name, declared.range, declared.unit);
              },
              [declared](const ScenarioFile& s) { return number_text(declared.real(const_cast<ScenarioFile&>(s))); }};
    case KeyKind::angle:
      return {declared,
              [declared](const YAML::Node& node, ScenarioFile& s, Reader& r) {
                declared.real(s) = deg_to_rad(r.number(node, declared.name, declared.range, "deg"));
              },
              [declared](const ScenarioFile& s) { return degrees_text(declared.real(const_cast<ScenarioFile&>(s))); }};
    case KeyKind::integer:
      return {
          declared,
          [declared](const YAML::Node& node, ScenarioFile& s, Reader& r) {
            declared.integer(s) = r.integer(node, declared.name, declared.range);
          },
          [declared](const ScenarioFile& s) { return std::to_string(declared.integer(const_cast<ScenarioFile&>(s))); }};
    case KeyKind::optional_real:
      return {declared,
              [declared](const YAML::Node& node, ScenarioFile& s, Reader& r) {
                if (node.IsNull()) {
                  declared.optional(s).reset();
                } else {
                  declared.optional(s) = r.number(node, declared.name, declared.range, declared.unit);
                }
              },
              [declared](const ScenarioFile& s) {
                const std::optional<double>& value = declared.optional(const_cast<ScenarioFile&>(s));
                return value ? number_text(*value) : std::string("null");
              }};
    case KeyKind::seed: return seed_field(declared);
    case KeyKind::choice: return choice_field(declared);
    case KeyKind::list: {
      const auto found = list_readers().find(key);
      if (found == list_readers().end()) throw std::logic_error(key + ": a list key without a reader in io");
      const ReadList read = found->second.first;
      return {declared,
              [declared, read](const YAML::Node& node, ScenarioFile& s, Reader& r) { read(node, declared, s, r); },
              found->second.second};
    }
  }
  throw std::logic_error(key + ": a key of an unknown kind");
}

const Field* find_field(const std::string& key) {
  for (const Field& field : fields()) {
    if (field.key.name == key) return &field;
  }
  return nullptr;
}

// The names directly below `prefix` in the key table, in table order.
std::vector<std::string> children_of(const std::string& prefix) {
  std::vector<std::string> names;
  const std::string head = prefix.empty() ? "" : prefix + ".";
  for (const Field& field : fields()) {
    if (field.key.name.rfind(head, 0) != 0) continue;
    const std::string rest = field.key.name.substr(head.size());
    const std::string name = rest.substr(0, rest.find('.'));
    if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
  }
  return names;
}

}  // namespace

const std::vector<Field>& fields() {
  static const std::vector<Field> table = [] {
    std::vector<Field> f;
    for (const Key<ScenarioFile>& declared : ScenarioFile::keys()) f.push_back(field_of(declared));
    return f;
  }();
  return table;
}

void walk(const YAML::Node& node, const std::string& prefix, ScenarioFile& file, Reader& reader) {
  const std::vector<std::string> known = children_of(prefix);
  reader.check_keys(node, prefix, known);
  for (const auto& entry : node) {
    const std::string key = join_key(prefix, entry.first.Scalar());
    if (const Field* field = find_field(key)) {
      field->read(entry.second, file, reader);
    } else if (!entry.second.IsNull()) {
      walk(entry.second, key, file, reader);
    }
  }
}

}  // namespace formation::io::detail
