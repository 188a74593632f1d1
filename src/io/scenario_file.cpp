#include "formation/io/scenario_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <span>
#include <sstream>

#include "formation/core/validation.hpp"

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

// Degrees rounded to 1e-9 so that 30° prints as 30 and not as the radian round trip's 29.999999999999996.
std::string degrees_text(double radians) { return number_text(std::round(rad_to_deg(radians) * 1e9) / 1e9); }

int line_of(const YAML::Node& node) { return node.Mark().line >= 0 ? node.Mark().line + 1 : 0; }

// A limit as the key table and the messages print it: powers of ten from 1e5 up and from 1e-4 down as
// "1e6", "1e-5"; the rest as format_value does ("0.001", "10000", "360").
std::string limit_text(double value) {
  if (value != 0.0 && std::isfinite(value)) {
    const double exponent = std::round(std::log10(std::abs(value)));
    if ((exponent >= 5.0 || exponent <= -4.0) && std::abs(value) == std::pow(10.0, exponent)) {
      return std::string(value < 0.0 ? "-" : "") + "1e" + std::to_string(static_cast<int>(exponent));
    }
  }
  return format_value(value);
}

// User text inside a message, quoted: printable ASCII as is, quotes and backslashes escaped, control
// characters and other bytes as \n, \t, \r or \xNN, so that a message is always one clean line; a text
// longer than 40 bytes is cut there and marked with its length.
std::string shown(const std::string& text) {
  constexpr std::size_t kShownBytes = 40;
  constexpr char kHex[] = "0123456789abcdef";
  std::string out = "\"";
  for (std::size_t i = 0; i < std::min(text.size(), kShownBytes); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c < 0x20 || c >= 0x7f) {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0xf];
    } else {
      out += static_cast<char>(c);
    }
  }
  out += "\"";
  if (text.size() > kShownBytes) out += "\u2026 (" + std::to_string(text.size()) + " bytes)";
  return out;
}

/// The values a numeric key accepts, [min, max] (or [min, max) when max_open). `words` says how a
/// refusal reads, so that the values each struct's validate() refused before the ranges existed are
/// refused in the same words.
struct Range {
  enum class Words {
    bounds,    ///< "v unit must be at least min unit" or "... at most max unit"
    positive,  ///< as bounds, except that v <= 0 "must be greater than 0"
    within,    ///< "v must be within [min, max]" (the words of the probabilities and formation.count)
  };
  double min{-std::numeric_limits<double>::infinity()};
  double max{std::numeric_limits<double>::infinity()};
  Words words{Words::bounds};
  bool max_open{false};
  std::string note;  ///< what the key table adds to the interval, e.g. a cross-check with another key

  [[nodiscard]] std::string text() const {
    return "[" + limit_text(min) + ", " + limit_text(max) + (max_open ? ")" : "]") + (note.empty() ? "" : "; " + note);
  }

  /// Why `value` (in `unit`) is refused, or "" when it is accepted.
  [[nodiscard]] std::string refusal(double value, const std::string& unit) const {
    const std::string v = format_value(value);
    if (!std::isfinite(value)) return v + " is not a finite number";
    const bool below = value < min;
    const bool above = max_open ? value >= max : value > max;
    if (!below && !above) return "";
    if (words == Words::within) {
      return v + " must be within [" + limit_text(min) + ", " + limit_text(max) + (max_open ? ")" : "]");
    }
    if (below && words == Words::positive && !(value > 0.0)) return v + " must be greater than 0";
    const std::string u = unit.empty() ? "" : " " + unit;
    if (below) return min == 0.0 ? v + " must be at least 0" : v + u + " must be at least " + limit_text(min) + u;
    return v + u + " must be at most " + limit_text(max) + u;
  }
};

Range bounds(double min, double max, std::string note = {}) { return {min, max, Range::Words::bounds, false, std::move(note)}; }
Range positive(double min, double max, std::string note = {}) {
  return {min, max, Range::Words::positive, false, std::move(note)};
}
Range within(double min, double max, bool max_open = false) { return {min, max, Range::Words::within, max_open, {}}; }

// The ranges several keys share. Generous for real robots and research; each keeps every product the
// planner and the simulator form (v²/a, t·v, R·J/Kt, gains × errors) far inside double's range.
const Range kCoordinate = bounds(-1e6, 1e6);        // m: a 2000 km square, any site of a formation
const Range kHeading = bounds(-360.0, 360.0);       // deg: one turn either way
const Range kSpeed = positive(1e-3, 100.0);         // m/s: 1 mm/s (micro-robots) to 360 km/h
const Range kAccel = positive(1e-3, 1000.0);        // m/s^2: up to 100 g
const Range kOffset = bounds(-1e4, 1e4);            // m: a follower within 10 km of its leader
const Range kFaultTime = bounds(0.0, 1e6);          // s: as long as the longest sim.duration
const Range kStdDev = positive(1e-9, 1e3);          // a standard deviation that must be > 0
const Range kNoise = bounds(0.0, 1e3);              // a standard deviation that may be 0 (no noise)
const Range kGain = bounds(0.0, 1e4);               // PID and Kanayama gains
const Range kMismatch = positive(0.01, 100.0);      // factor of a simulated motor on the nominal one

// The longest lists a file may give; beyond them the lists are typos or generated nonsense, and each
// item costs work in every sample.
constexpr std::size_t kMaxWaypoints = 1000;
constexpr std::size_t kMaxFollowers = 10000;
constexpr std::size_t kMaxAnchors = 64;
constexpr std::size_t kMaxFaults = 1000;

std::string list_refusal(std::size_t count, std::size_t limit) {
  return std::to_string(count) + " items given, at most " + std::to_string(limit) + " are allowed";
}

struct Reader {
  std::string source;
  std::map<std::string, int> lines;

  [[noreturn]] void fail(const YAML::Node& node, const std::string& key, const std::string& message) const {
    throw ScenarioError(source, line_of(node), key, message);
  }

  // A quoted scalar ("1.0", '3') or one tagged !!str is a string in YAML, whatever it spells: yaml-cpp
  // would convert it to a number all the same, so it is refused where a number is required.
  void require_unquoted(const YAML::Node& node, const std::string& key, const std::string& what) const {
    if (node.Tag() == "!" || node.Tag() == "tag:yaml.org,2002:str") {
      fail(node, key, "expected " + what + ", got the quoted string " + shown(node.Scalar()) +
                          " (write a number without quotes)");
    }
  }

  double number(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "expected a number");
    require_unquoted(node, key, "a number");
    try {
      return node.as<double>();
    } catch (const YAML::Exception&) {
      fail(node, key, "expected a number, got " + shown(node.Scalar()));
    }
  }

  /// A number within `range`, in `unit`.
  double number(const YAML::Node& node, const std::string& key, const Range& range, const std::string& unit) const {
    const double value = number(node, key);
    if (const std::string refusal = range.refusal(value, unit); !refusal.empty()) fail(node, key, refusal);
    return value;
  }

  int integer(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "expected an integer");
    require_unquoted(node, key, "an integer");
    try {
      return node.as<int>();
    } catch (const YAML::Exception&) {
      fail(node, key, "expected an integer, got " + shown(node.Scalar()));
    }
  }

  int integer(const YAML::Node& node, const std::string& key, const Range& range) const {
    const int value = integer(node, key);
    if (const std::string refusal = range.refusal(value, ""); !refusal.empty()) fail(node, key, refusal);
    return value;
  }

  std::string text(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "expected a string");
    return node.Scalar();
  }

  /// A robot's name (a follower's, its leader's, a push's robot).
  std::string robot_name(const YAML::Node& node, const std::string& key) const {
    const std::string name = text(node, key);
    if (name.empty()) fail(node, key, "must not be empty");
    if (!is_robot_name(name)) fail(node, key, shown(name) + " is not a robot name: " + std::string(kRobotNameRule));
    return name;
  }

  /// The length of a list, refused beyond `limit`.
  void require_length(const YAML::Node& node, const std::string& key, std::size_t limit) const {
    if (node.size() > limit) fail(node, key, list_refusal(node.size(), limit));
  }

  /// Checks that a mapping has only `known` keys, recording each key's line under `prefix`.
  void check_keys(const YAML::Node& node, const std::string& prefix, const std::vector<std::string>& known) {
    if (!node.IsMap()) {
      fail(node, prefix, (prefix.empty() ? "the document must be a YAML mapping with keys " : "expected a mapping with keys ") +
                             join(known));
    }
    for (const auto& entry : node) {
      const std::string name = entry.first.Scalar();
      // A key of control characters, quotes or other bytes, or a very long one, is shown escaped and cut:
      // it may hold anything.
      const bool plain = !name.empty() && name.size() <= kMaxRobotNameLength && std::all_of(name.begin(), name.end(), [](char c) {
        return c >= 0x20 && c < 0x7f && c != '"' && c != '\\';
      });
      const std::string key = join_key(prefix, plain ? name : shown(name));
      // yaml-cpp accepts a repeated key without a word (a lookup finds the first, iteration sees both);
      // a value set twice is a mistake.
      if (const auto [seen, added] = lines.try_emplace(key, line_of(entry.first)); !added) {
        fail(entry.first, key, "set twice (first on line " + std::to_string(seen->second) + ")");
      }
      if (std::find(known.begin(), known.end(), name) == known.end()) {
        const std::string suggestion = plain ? nearest_key(name, known) : std::string();
        fail(entry.first, key,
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

/// One scenario key: how to read it, show it in the default file and put it in JSON, and the values it
/// accepts (`range`, for the key table; the reader enforces it).
struct Field {
  std::string key;
  std::string unit;
  std::string meaning;
  std::function<void(const YAML::Node&, Scenario&, Reader&)> read;
  std::function<std::string(const Scenario&)> show;  ///< YAML text of the value (flow style for lists)
  std::string range;                                  ///< the accepted values as the key table prints them
};

template <class Access>
Field real(std::string key, std::string unit, std::string meaning, Range range, Access access) {
  const std::string doc = range.text();
  return {key, unit, std::move(meaning),
          [key, unit, range, access](const YAML::Node& node, Scenario& s, Reader& r) {
            access(s) = r.number(node, key, range, unit);
          },
          [access](const Scenario& s) { Scenario copy = s; return number_text(access(copy)); }, doc};
}

template <class Access>
Field integer(std::string key, std::string unit, std::string meaning, Range range, Access access) {
  const std::string doc = range.text();
  return {key, std::move(unit), std::move(meaning),
          [key, range, access](const YAML::Node& node, Scenario& s, Reader& r) { access(s) = r.integer(node, key, range); },
          [access](const Scenario& s) { Scenario copy = s; return std::to_string(access(copy)); }, doc};
}

template <class Access>
Field angle(std::string key, std::string meaning, Access access) {
  return {key, "deg", std::move(meaning),
          [key, access](const YAML::Node& node, Scenario& s, Reader& r) {
            access(s) = deg_to_rad(r.number(node, key, kHeading, "deg"));
          },
          [access](const Scenario& s) { Scenario copy = s; return degrees_text(access(copy)); }, kHeading.text()};
}

template <class Enum, class Access>
Field choice(std::string key, std::string meaning, std::span<const EnumName<Enum>> table, Access access) {
  std::vector<std::pair<std::string, Enum>> names;
  for (const EnumName<Enum>& entry : table) names.emplace_back(entry.name, entry.value);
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
            r.fail(node, key, shown(text) + " is not one of " + Reader::join(known) +
                                  (suggestion.empty() ? "" : "; did you mean \"" + suggestion + "\"?"));
          },
          [access, name_of](const Scenario& s) { Scenario copy = s; return name_of(access(copy)); }, ""};
}

template <class Access>
Field optional_real(std::string key, std::string unit, std::string meaning, Range range, Access access) {
  const std::string doc = "null or " + range.text();
  return {key, unit, std::move(meaning),
          [key, unit, range, access](const YAML::Node& node, Scenario& s, Reader& r) {
            if (node.IsNull()) {
              access(s).reset();
            } else {
              access(s) = r.number(node, key, range, unit);
            }
          },
          [access](const Scenario& s) { Scenario copy = s; return access(copy) ? number_text(*access(copy)) : std::string("null"); },
          doc};
}

template <class Access>
Field seed(std::string key, std::string meaning, Access access) {
  return {key, "", std::move(meaning),
          [key, access](const YAML::Node& node, Scenario& s, Reader& r) {
            if (!node.IsScalar()) r.fail(node, key, "expected a non-negative integer");
            r.require_unquoted(node, key, "a non-negative integer");
            try {
              if (node.Scalar().find('-') != std::string::npos) throw YAML::BadConversion(node.Mark());
              access(s) = node.as<std::uint64_t>();
            } catch (const YAML::Exception&) {
              r.fail(node, key, "expected a non-negative integer, got " + shown(node.Scalar()));
            }
          },
          [access](const Scenario& s) { Scenario copy = s; return std::to_string(access(copy)); }, "[0, 2^64 - 1]"};
}

/// A list of small mappings of at most `max_items`: `item_keys` are the keys each item may have,
/// `read_item` fills one element from a checked item, `show_item` prints one in YAML flow style.
template <class Element, class Access, class ReadItem, class ShowItem>
Field list(std::string key, std::string unit, std::string meaning, std::size_t max_items, std::string items_range,
           std::vector<std::string> item_keys, Access access, ReadItem read_item, ShowItem show_item) {
  return {key, std::move(unit), std::move(meaning),
          [=](const YAML::Node& node, Scenario& s, Reader& r) {
            if (node.IsNull()) {
              access(s).clear();
              return;
            }
            if (!node.IsSequence()) r.fail(node, key, "expected a list");
            r.require_length(node, key, max_items);
            std::vector<Element> items;
            for (std::size_t i = 0; i < node.size(); ++i) {
              const std::string item = key + "[" + std::to_string(i) + "]";
              if (!item_keys.empty()) r.check_keys(node[i], item, item_keys);
              items.push_back(read_item(node[i], item, r));
            }
            access(s) = std::move(items);
          },
          [=](const Scenario& s) {
            Scenario copy = s;
            std::string out = "[";
            for (const Element& element : access(copy)) out += (out.size() > 1 ? ", " : "") + show_item(element);
            return out + "]";
          },
          "at most " + std::to_string(max_items) + " items" + (items_range.empty() ? "" : "; " + items_range)};
}

Field followers_field() {
  const std::string key = "formation.followers";
  return {key, "list", "custom shape: [{name, x, y, leader}] offsets in m in the leader's frame (x forward, y left)",
          [key](const YAML::Node& node, Scenario& s, Reader& r) {
            if (!node.IsSequence()) r.fail(node, key, "expected a list of {name, x, y, leader}");
            r.require_length(node, key, kMaxFollowers);
            s.formation.followers.clear();
            for (std::size_t i = 0; i < node.size(); ++i) {
              const std::string item = key + "[" + std::to_string(i) + "]";
              r.check_keys(node[i], item, {"name", "x", "y", "leader"});
              if (!node[i]["name"]) r.fail(node[i], item + ".name", "every follower needs a name");
              FollowerSpec follower;
              follower.name = r.robot_name(node[i]["name"], item + ".name");
              if (node[i]["x"]) follower.offset.x() = r.number(node[i]["x"], item + ".x", kOffset, "m");
              if (node[i]["y"]) follower.offset.y() = r.number(node[i]["y"], item + ".y", kOffset, "m");
              if (node[i]["leader"]) follower.parent = r.robot_name(node[i]["leader"], item + ".leader");
              s.formation.followers.push_back(follower);
            }
          },
          [](const Scenario& s) {
            std::string out = "[";
            for (const FollowerSpec& f : s.formation.followers) {
              out += (out.size() > 1 ? ", " : "") + std::string("{name: ") + f.name + ", x: " + number_text(f.offset.x()) +
                     ", y: " + number_text(f.offset.y()) + (f.parent == kLeaderName ? "" : ", leader: " + f.parent) + "}";
            }
            return out + "]";
          },
          "at most " + std::to_string(kMaxFollowers) + " items; x, y in " + kOffset.text() +
              " m; name, leader: a letter, then letters, digits or _, at most 64 characters"};
}

Field output_robots_field() {
  const std::string key = "output.robots";
  return {key, "", "robots whose rows plan.csv and robots.csv hold: all, or a list of names",
          [key](const YAML::Node& node, Scenario& s, Reader& r) {
            if (node.IsScalar() && node.Scalar() == "all") {
              s.output.robots.clear();
              return;
            }
            if (!node.IsSequence()) r.fail(node, key, "expected all or a list of robot names");
            r.require_length(node, key, kMaxFollowers + 1);
            s.output.robots.clear();
            for (std::size_t i = 0; i < node.size(); ++i) {
              s.output.robots.push_back(r.robot_name(node[i], key + "[" + std::to_string(i) + "]"));
            }
          },
          [](const Scenario& s) {
            if (s.output.robots.empty()) return std::string("all");
            std::string out = "[";
            for (const std::string& name : s.output.robots) out += (out.size() > 1 ? ", " : "") + name;
            return out + "]";
          },
          "all, or at most " + std::to_string(kMaxFollowers + 1) + " names"};
}

const std::vector<Field>& fields() {
  static const std::vector<Field> table = [] {
    std::vector<Field> f;
    f.push_back(real("leader.start.x", "m", "leader's start position", kCoordinate, [](Scenario& s) -> double& { return s.leader.start.x; }));
    f.push_back(real("leader.start.y", "m", "", kCoordinate, [](Scenario& s) -> double& { return s.leader.start.y; }));
    f.push_back(angle("leader.start.heading_deg", "θ1, counter-clockwise from +x", [](Scenario& s) -> double& { return s.leader.start.heading; }));
    f.push_back(real("leader.goal.x", "m", "leader's goal position", kCoordinate, [](Scenario& s) -> double& { return s.leader.goal.x; }));
    f.push_back(real("leader.goal.y", "m", "", kCoordinate, [](Scenario& s) -> double& { return s.leader.goal.y; }));
    f.push_back(angle("leader.goal.heading_deg", "θ2", [](Scenario& s) -> double& { return s.leader.goal.heading; }));
    f.push_back(choice<PathKind>("leader.path", "path between the poses (cubic: the paper's y(x), eq 1-2)",
                                 kPathKindNames,
                                 [](Scenario& s) -> PathKind& { return s.leader.path; }));
    f.push_back(real("leader.max_speed", "m/s", "V_max of the trapezoidal profile", kSpeed, [](Scenario& s) -> double& { return s.leader.max_speed; }));
    f.push_back(real("leader.max_accel", "m/s^2", "a_max of the trapezoidal profile", kAccel, [](Scenario& s) -> double& { return s.leader.max_accel; }));
    f.push_back(list<Waypoint>(
        "leader.waypoints", "", "[{x, y, heading_deg (optional)}] between start and goal (hermite, quintic)", kMaxWaypoints,
        "x, y in " + kCoordinate.text() + " m; heading_deg in " + kHeading.text(), {"x", "y", "heading_deg"},
        [](Scenario& s) -> std::vector<Waypoint>& { return s.leader.waypoints; },
        [](const YAML::Node& item, const std::string& key, Reader& r) {
          Waypoint w;
          if (!item["x"] || !item["y"]) r.fail(item, key, "every waypoint needs x and y");
          w.x = r.number(item["x"], key + ".x", kCoordinate, "m");
          w.y = r.number(item["y"], key + ".y", kCoordinate, "m");
          if (item["heading_deg"]) w.heading = deg_to_rad(r.number(item["heading_deg"], key + ".heading_deg", kHeading, "deg"));
          return w;
        },
        [](const Waypoint& w) {
          return "{x: " + number_text(w.x) + ", y: " + number_text(w.y) +
                 (w.heading ? ", heading_deg: " + degrees_text(*w.heading) : std::string()) + "}";
        }));
    f.push_back(choice<TimeScaling>("leader.time_scaling", "auto: slow the leader where a robot would break a wheel limit",
                                    kTimeScalingNames,
                                    [](Scenario& s) -> TimeScaling& { return s.leader.time_scaling; }));
    f.push_back(real("robot.wheel_base", "m", "l, distance between the wheels", positive(1e-3, 100.0), [](Scenario& s) -> double& { return s.robot.wheel_base; }));
    f.push_back(real("robot.max_wheel_speed", "m/s", "limit of every wheel", kSpeed, [](Scenario& s) -> double& { return s.robot.max_wheel_speed; }));
    f.push_back(real("robot.max_wheel_accel", "m/s^2", "limit of every wheel", kAccel, [](Scenario& s) -> double& { return s.robot.max_wheel_accel; }));
    f.push_back(real("robot.min_separation", "m", "a plan whose robots come closer is refused; closer in a run: a near miss", bounds(0.0, 1e4), [](Scenario& s) -> double& { return s.robot.min_separation; }));
    f.push_back(real("robot.radius", "m", "each robot's footprint: closer than twice it in a run, two robots collide", bounds(1e-3, 100.0), [](Scenario& s) -> double& { return s.robot.radius; }));
    f.push_back(choice<FormationShape>(
        "formation.shape", "formation shape (custom: the followers list)",
        kFormationShapeNames,
        [](Scenario& s) -> FormationShape& { return s.formation.shape; }));
    f.push_back(real("formation.side", "m", "d, side of the triangle (eq 18, 20) and the diamond", positive(1e-3, 1e4), [](Scenario& s) -> double& { return s.formation.side; }));
    f.push_back(real("formation.spacing", "m", "distance between neighbours: line, column, wedge, grid", positive(1e-3, 1e4), [](Scenario& s) -> double& { return s.formation.spacing; }));
    // count keeps the limit (and the words) FormationParams::validate has always had.
    f.push_back(integer("formation.count", "", "number of followers: line, column, wedge, grid", within(1.0, 50000.0), [](Scenario& s) -> int& { return s.formation.count; }));
    f.push_back(integer("formation.columns", "", "robots per row: grid", bounds(1.0, 1e4), [](Scenario& s) -> int& { return s.formation.columns; }));
    f.push_back(followers_field());
    // dt: at most 0.1 s, the control step the tracking and the wheel PIDs were designed for; at least
    // 10 µs, below which a run of any length is only round-off.
    f.push_back(real("sim.dt", "s", "sampling and control step", positive(1e-5, 0.1), [](Scenario& s) -> double& { return s.sim.dt; }));
    f.push_back(optional_real("sim.duration", "s", "simulated time (null: the plan's duration plus sim.settle_time)",
                              positive(1e-5, 1e6, "at least sim.dt"),
                              [](Scenario& s) -> std::optional<double>& { return s.sim.duration; }));
    f.push_back(real("sim.settle_time", "s", "simulated after the plan ends", bounds(0.0, 1e5), [](Scenario& s) -> double& { return s.sim.settle_time; }));
    f.push_back(seed("sim.seed", "seeds every random generator: same seed, same outputs", [](Scenario& s) -> std::uint64_t& { return s.sim.seed; }));
    f.push_back(real("output.rate", "Hz", "rows per second of plan.csv and robots.csv (0: every sim.dt sample)",
                     bounds(0.0, 1e5, "at most 1/sim.dt"), [](Scenario& s) -> double& { return s.output.rate; }));
    f.push_back(output_robots_field());

    f.push_back(list<Eigen::Vector3d>(
        "uwb.anchors", "m", "fixed anchors [x, y, z]; at least 3, not all on one line", kMaxAnchors,
        "x, y, z in " + kCoordinate.text() + " m", {}, [](Scenario& s) -> std::vector<Eigen::Vector3d>& { return s.uwb.anchors; },
        [](const YAML::Node& item, const std::string& key, Reader& r) {
          if (!item.IsSequence() || item.size() != 3) r.fail(item, key, "expected [x, y, z] in m");
          const Eigen::Vector3d anchor(r.number(item[0], key + "[0]"), r.number(item[1], key + "[1]"), r.number(item[2], key + "[2]"));
          // A point with a NaN or an infinity is refused whole by UwbParams::validate ("is not a finite point").
          if (anchor.allFinite()) {
            for (int i = 0; i < 3; ++i) static_cast<void>(r.number(item[i], key + "[" + std::to_string(i) + "]", kCoordinate, "m"));
          }
          return anchor;
        },
        [](const Eigen::Vector3d& a) { return "[" + number_text(a.x()) + ", " + number_text(a.y()) + ", " + number_text(a.z()) + "]"; }));
    f.push_back(real("uwb.tag_height", "m", "height of every robot's tag", bounds(-1e4, 1e4), [](Scenario& s) -> double& { return s.uwb.tag_height; }));
    f.push_back(real("uwb.range_noise_std", "m", "sigma of the Gaussian range noise", kStdDev, [](Scenario& s) -> double& { return s.uwb.range_noise_std; }));
    // rate: at most one fix per control step (checked with sim.dt by Scenario::validate).
    f.push_back(real("uwb.rate", "Hz", "ranging rate; leaders broadcast their state at this rate too", positive(0.1, 1000.0, "at most 1/sim.dt"),
                     [](Scenario& s) -> double& { return s.uwb.rate; }));
    f.push_back(real("uwb.loss_probability", "", "chance that a range is lost", within(0.0, 1.0, true), [](Scenario& s) -> double& { return s.uwb.loss_probability; }));
    f.push_back(real("uwb.outlier_probability", "", "chance that a range carries an NLOS bias", within(0.0, 1.0, true), [](Scenario& s) -> double& { return s.uwb.outlier_probability; }));
    f.push_back(real("uwb.outlier_magnitude", "m", "an outlier adds a bias uniform in (0, this]", positive(1e-9, 1e4), [](Scenario& s) -> double& { return s.uwb.outlier_magnitude; }));
    f.push_back(real("uwb.max_range", "m", "anchors farther than this give no range", positive(1e-3, 1e7), [](Scenario& s) -> double& { return s.uwb.max_range; }));

    // The motor: each constant within about three decades of the default's either way, which spans
    // hobby gear motors to wheel-hub drives (the constants are at the wheel shaft, gear ratio included).
    f.push_back(real("motor.resistance", "ohm", "nominal armature resistance", positive(1e-3, 1e3), [](Scenario& s) -> double& { return s.motor.nominal.resistance; }));
    f.push_back(real("motor.inductance", "H", "nominal armature inductance", positive(1e-6, 1.0), [](Scenario& s) -> double& { return s.motor.nominal.inductance; }));
    f.push_back(real("motor.torque_constant", "N m/A", "at the wheel shaft", positive(1e-3, 1e3), [](Scenario& s) -> double& { return s.motor.nominal.torque_constant; }));
    f.push_back(real("motor.backemf_constant", "V s/rad", "at the wheel shaft", positive(1e-3, 1e3), [](Scenario& s) -> double& { return s.motor.nominal.backemf_constant; }));
    f.push_back(real("motor.rotor_inertia", "kg m^2", "rotor and gearbox at the wheel shaft", positive(1e-6, 100.0), [](Scenario& s) -> double& { return s.motor.nominal.rotor_inertia; }));
    f.push_back(real("motor.viscous_friction", "N m s/rad", "at the wheel shaft", positive(1e-6, 100.0), [](Scenario& s) -> double& { return s.motor.nominal.viscous_friction; }));
    f.push_back(real("motor.wheel_radius", "m", "", positive(1e-3, 10.0), [](Scenario& s) -> double& { return s.motor.nominal.wheel_radius; }));
    f.push_back(real("motor.max_voltage", "V", "supply rail; commands are clamped to it", positive(0.1, 1000.0), [](Scenario& s) -> double& { return s.motor.nominal.max_voltage; }));
    f.push_back(real("motor.body_mass", "kg", "whole robot", positive(1e-3, 1e5), [](Scenario& s) -> double& { return s.motor.body_mass; }));
    f.push_back(real("motor.yaw_inertia", "kg m^2", "about the vertical axis", positive(1e-6, 1e5), [](Scenario& s) -> double& { return s.motor.yaw_inertia; }));
    for (const char* side : {"left", "right"}) {
      const std::string prefix = std::string("motor.") + side + "_mismatch.";
      const bool left = std::string(side) == "left";
      const auto mismatch = [left](Scenario& s) -> MotorMismatch& { return left ? s.motor.left_mismatch : s.motor.right_mismatch; };
      const std::string what = std::string("simulated ") + side + " motor's factor on the nominal ";
      f.push_back(real(prefix + "resistance", "", what + "resistance", kMismatch, [mismatch](Scenario& s) -> double& { return mismatch(s).resistance; }));
      f.push_back(real(prefix + "inductance", "", what + "inductance", kMismatch, [mismatch](Scenario& s) -> double& { return mismatch(s).inductance; }));
      f.push_back(real(prefix + "torque_constant", "", what + "torque constant", kMismatch, [mismatch](Scenario& s) -> double& { return mismatch(s).torque_constant; }));
      f.push_back(real(prefix + "backemf_constant", "", what + "back-EMF constant", kMismatch, [mismatch](Scenario& s) -> double& { return mismatch(s).backemf_constant; }));
      f.push_back(real(prefix + "rotor_inertia", "", what + "rotor inertia", kMismatch, [mismatch](Scenario& s) -> double& { return mismatch(s).rotor_inertia; }));
      f.push_back(real(prefix + "viscous_friction", "", what + "friction", kMismatch, [mismatch](Scenario& s) -> double& { return mismatch(s).viscous_friction; }));
    }

    f.push_back(real("pid.kp", "V/(m/s)", "wheel PID proportional gain", kGain, [](Scenario& s) -> double& { return s.pid.kp; }));
    f.push_back(real("pid.ki", "V/m", "integral gain", kGain, [](Scenario& s) -> double& { return s.pid.ki; }));
    f.push_back(real("pid.kd", "V s^2/m", "derivative gain, on the measurement", kGain, [](Scenario& s) -> double& { return s.pid.kd; }));
    f.push_back(real("pid.derivative_filter_time", "s", "first-order filter of the derivative", bounds(0.0, 100.0), [](Scenario& s) -> double& { return s.pid.derivative_filter_time; }));
    f.push_back(real("pid.antiwindup_gain", "1/s", "back-calculation gain", kGain, [](Scenario& s) -> double& { return s.pid.antiwindup_gain; }));
    f.push_back(real("pid.setpoint_weight", "", "weight of the setpoint in the proportional term", within(0.0, 1.0), [](Scenario& s) -> double& { return s.pid.setpoint_weight; }));

    f.push_back(choice<ControlMode>("control.mode", "closed_loop: feedback on the estimated pose; open_loop: the paper's",
                                    kControlModeNames,
                                    [](Scenario& s) -> ControlMode& { return s.control.mode; }));
    f.push_back(real("control.k_x", "1/s", "Kanayama along-track gain", kGain, [](Scenario& s) -> double& { return s.control.gains.k_x; }));
    f.push_back(real("control.k_y", "1/m^2", "Kanayama cross-track gain", kGain, [](Scenario& s) -> double& { return s.control.gains.k_y; }));
    f.push_back(real("control.k_theta", "1/m", "Kanayama heading gain", kGain, [](Scenario& s) -> double& { return s.control.gains.k_theta; }));
    f.push_back(choice<WheelControlMode>("control.wheels", "pid, or feedforward_only (the paper's \"without PID\")",
                                         kWheelControlModeNames,
                                         [](Scenario& s) -> WheelControlMode& { return s.wheels; }));
    f.push_back(real("control.odometry_noise", "m/s", "sigma of each wheel encoder's speed", kNoise, [](Scenario& s) -> double& { return s.sim.odometry_noise; }));
    f.push_back(real("control.leader_timeout", "s", "without a leader state for this long, a follower brakes to a stop", positive(1e-5, 1e6), [](Scenario& s) -> double& { return s.control.parent_timeout; }));
    f.push_back(real("control.max_decel", "m/s^2", "braking when the leader is lost", kAccel, [](Scenario& s) -> double& { return s.control.max_decel; }));
    f.push_back(real("control.open_loop_min_chord", "m", "open_loop: differentiate desired positions over chords at least this long", bounds(0.0, 1e4), [](Scenario& s) -> double& { return s.control.open_loop_min_chord; }));

    f.push_back(real("ekf.speed_noise_std", "m/s", "odometry speed noise the filter assumes", kNoise, [](Scenario& s) -> double& { return s.ekf.speed_noise_std; }));
    f.push_back(real("ekf.yaw_rate_noise_std", "rad/s", "odometry turn-rate noise the filter assumes", kNoise, [](Scenario& s) -> double& { return s.ekf.yaw_rate_noise_std; }));
    f.push_back(real("ekf.initial_position_std", "m", "how well each robot knows its start position", kStdDev, [](Scenario& s) -> double& { return s.ekf.initial_position_std; }));
    f.push_back(real("ekf.initial_heading_std", "rad", "how well each robot knows its start heading", kStdDev, [](Scenario& s) -> double& { return s.ekf.initial_heading_std; }));
    // gate: up to 1e10, a gate that lets every fix through (the EKF's tests use 1e9 for that).
    f.push_back(real("ekf.gate", "", "chi-square gate on a UWB fix's innovation (2 dof)", positive(1e-3, 1e10), [](Scenario& s) -> double& { return s.ekf.gate; }));

    f.push_back(list<PushFault>(
        "faults.pushes", "", "[{robot, time (s), dx, dy (m)}]: a robot displaced at a time", kMaxFaults,
        "robot: a robot's name; time in " + kFaultTime.text() + " s; dx, dy in " + kOffset.text() + " m",
        {"robot", "time", "dx", "dy"},
        [](Scenario& s) -> std::vector<PushFault>& { return s.faults.pushes; },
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
          return "{robot: " + p.robot + ", time: " + number_text(p.time) + ", dx: " + number_text(p.displacement.x()) +
                 ", dy: " + number_text(p.displacement.y()) + "}";
        }));
    f.push_back(list<AnchorFailure>(
        "faults.anchor_failures", "", "[{anchor (index), time (s)}]: an anchor stops answering", kMaxFaults,
        "anchor: an index into uwb.anchors; time in " + kFaultTime.text() + " s", {"anchor", "time"},
        [](Scenario& s) -> std::vector<AnchorFailure>& { return s.faults.anchor_failures; },
        [](const YAML::Node& item, const std::string& key, Reader& r) {
          AnchorFailure failure;
          if (!item["anchor"]) r.fail(item, key + ".anchor", "every anchor failure names an anchor index");
          const int anchor = r.integer(item["anchor"], key + ".anchor");
          if (anchor < 0) r.fail(item["anchor"], key + ".anchor", std::to_string(anchor) + " must be at least 0");
          failure.anchor = static_cast<std::size_t>(anchor);
          if (item["time"]) failure.time = r.number(item["time"], key + ".time", kFaultTime, "s");
          return failure;
        },
        [](const AnchorFailure& a) { return "{anchor: " + std::to_string(a.anchor) + ", time: " + number_text(a.time) + "}"; }));
    f.push_back(list<OutlierBurst>(
        "faults.outliers", "", "[{start, end (s), probability}]: a burst of range outliers", kMaxFaults,
        "start < end in " + kFaultTime.text() + " s; probability in [0, 1]", {"start", "end", "probability"},
        [](Scenario& s) -> std::vector<OutlierBurst>& { return s.faults.outliers; },
        [](const YAML::Node& item, const std::string& key, Reader& r) {
          OutlierBurst burst;
          if (item["start"]) burst.start = r.number(item["start"], key + ".start", kFaultTime, "s");
          if (item["end"]) burst.end = r.number(item["end"], key + ".end", kFaultTime, "s");
          if (item["probability"]) burst.probability = r.number(item["probability"], key + ".probability", within(0.0, 1.0), "");
          return burst;
        },
        [](const OutlierBurst& b) {
          return "{start: " + number_text(b.start) + ", end: " + number_text(b.end) + ", probability: " + number_text(b.probability) + "}";
        }));
    f.push_back(real("faults.recovery_tolerance", "m", "recovered once the error is back within this", positive(1e-6, 1e4), [](Scenario& s) -> double& { return s.faults.recovery_tolerance; }));
    f.push_back(real("faults.recovery_hold", "s", "... and stays there this long", bounds(0.0, 1e5), [](Scenario& s) -> double& { return s.faults.recovery_hold; }));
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

// A ParameterError from validate() as the file's error, at the line of its key.
ScenarioError located(const ParameterError& error, const std::string& source, const std::map<std::string, int>& lines) {
  const std::string prefix = error.field() + ": ";
  const std::string what = error.what();
  return ScenarioError(source, line_for(lines, error.field()), error.field(),
                       what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what);
}

// A streaming pass over the text before any node is built: counts the nodes (refused beyond
// kMaxScenarioNodes, where the limit is crossed) and refuses a second document, even an empty one
// after a trailing `---`, which YAML::Load would silently drop.
class Census : public YAML::EventHandler {
 public:
  explicit Census(const std::string& source) : source_(source) {}

  void OnDocumentStart(const YAML::Mark& mark) override {
    if (++documents_ > 1) {
      throw ScenarioError(source_, mark.line + 1, "",
                          "a second YAML document (after the first one's end, `---` or `...`) is not read: a "
                          "scenario file holds one document");
    }
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t /*anchor*/) override { node(mark); }
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t /*anchor*/) override { node(mark); }
  void OnScalar(const YAML::Mark& mark, const std::string& /*tag*/, YAML::anchor_t /*anchor*/,
                const std::string& /*value*/) override {
    node(mark);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string& /*tag*/, YAML::anchor_t /*anchor*/,
                       YAML::EmitterStyle::value /*style*/) override {
    node(mark);
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark& mark, const std::string& /*tag*/, YAML::anchor_t /*anchor*/,
                  YAML::EmitterStyle::value /*style*/) override {
    node(mark);
  }
  void OnMapEnd() override {}

 private:
  void node(const YAML::Mark& mark) {
    if (++nodes_ > kMaxScenarioNodes) {
      throw ScenarioError(source_, mark.line + 1, "",
                          "more than " + std::to_string(kMaxScenarioNodes) +
                              " YAML nodes (values, lists and mappings): no scenario is that large (limit " +
                              std::to_string(kMaxScenarioNodes) + ")");
    }
  }

  const std::string& source_;
  int documents_{0};
  std::size_t nodes_{0};
};

// The file's one document, after the census.
YAML::Node load_document(const std::string& text, const std::string& source) {
  try {
    std::istringstream stream(text);
    YAML::Parser parser(stream);
    Census census(source);
    while (parser.HandleNextDocument(census)) {
    }
    return YAML::Load(text);
  } catch (const YAML::ParserException& error) {
    throw ScenarioError(source, error.mark.line + 1, "", "malformed YAML: " + error.msg);
  }
}

std::string file_type_name(std::filesystem::file_type type) {
  switch (type) {
    case std::filesystem::file_type::directory: return "a directory";
    case std::filesystem::file_type::character: return "a character device";
    case std::filesystem::file_type::block: return "a block device";
    case std::filesystem::file_type::fifo: return "a FIFO";
    case std::filesystem::file_type::socket: return "a socket";
    case std::filesystem::file_type::symlink: return "a symbolic link";
    default: return "of an unknown type";
  }
}

std::filesystem::file_type file_type_of(mode_t mode) {
  if (S_ISREG(mode)) return std::filesystem::file_type::regular;
  if (S_ISDIR(mode)) return std::filesystem::file_type::directory;
  if (S_ISCHR(mode)) return std::filesystem::file_type::character;
  if (S_ISBLK(mode)) return std::filesystem::file_type::block;
  if (S_ISFIFO(mode)) return std::filesystem::file_type::fifo;
  if (S_ISSOCK(mode)) return std::filesystem::file_type::socket;
  return std::filesystem::file_type::unknown;
}

std::string too_large(std::uintmax_t bytes) {
  return "the file is " + std::to_string(bytes) + " bytes (limit " + std::to_string(kMaxScenarioFileBytes) + ")";
}

// The text of a scenario file: a regular file of at most kMaxScenarioFileBytes. Its type and size are
// checked before it is opened, so that a FIFO is never opened (opening one blocks until a writer
// comes) and /dev/zero never read; opened without blocking and checked again on the open descriptor,
// in case the path was replaced in between; read to at most one byte past the limit.
std::string read_scenario_file(const std::filesystem::path& file) {
  const std::string name = file.string();
  std::error_code error;
  const std::filesystem::file_status status = std::filesystem::status(file, error);
  if (error) throw ScenarioError(name, 0, "", "cannot open the scenario file: " + error.message());
  if (!std::filesystem::is_regular_file(status)) {
    throw ScenarioError(name, 0, "", "not a regular file (" + file_type_name(status.type()) + ")");
  }
  const std::uintmax_t size = std::filesystem::file_size(file, error);
  if (error) throw ScenarioError(name, 0, "", "cannot open the scenario file: " + error.message());
  if (size > kMaxScenarioFileBytes) throw ScenarioError(name, 0, "", too_large(size));

  const int fd = ::open(name.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) throw ScenarioError(name, 0, "", std::string("cannot open the scenario file: ") + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat opened {};
  if (::fstat(fd, &opened) != 0) throw ScenarioError(name, 0, "", std::string("cannot read the scenario file: ") + std::strerror(errno));
  if (!S_ISREG(opened.st_mode)) {
    throw ScenarioError(name, 0, "", "not a regular file (" + file_type_name(file_type_of(opened.st_mode)) + ")");
  }
  if (static_cast<std::uintmax_t>(opened.st_size) > kMaxScenarioFileBytes) {
    throw ScenarioError(name, 0, "", too_large(static_cast<std::uintmax_t>(opened.st_size)));
  }
  std::string text;
  char buffer[65536];
  for (;;) {
    const ssize_t got = ::read(fd, buffer, sizeof buffer);
    if (got < 0) {
      if (errno == EINTR) continue;
      throw ScenarioError(name, 0, "", std::string("cannot read the scenario file: ") + std::strerror(errno));
    }
    if (got == 0) break;
    text.append(buffer, static_cast<std::size_t>(got));
    if (text.size() > kMaxScenarioFileBytes) throw ScenarioError(name, 0, "", too_large(text.size()));  // it grew
  }
  return text;
}

}  // namespace

Scenario parse_scenario(const std::string& text, const std::string& source) {
  Reader reader{source, {}};
  const YAML::Node root = load_document(text, source);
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
    throw located(error, source, reader.lines);
  }
  return scenario;
}

Scenario load_scenario(const std::filesystem::path& file) { return parse_scenario(read_scenario_file(file), file.string()); }

ScenarioError locate_error(const ParameterError& error, const std::filesystem::path& file) {
  Reader reader{file.string(), {}};
  try {
    const YAML::Node root = load_document(read_scenario_file(file), file.string());
    Scenario ignored;
    if (!root.IsNull()) walk(root, "", ignored, reader);
  } catch (const std::exception&) {
    // A file that no longer reads or parses: the lines recorded so far, possibly none.
  }
  return located(error, file.string(), reader.lines);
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
  if (const auto [end, error] = std::from_chars(text.data(), last, unsigned_integer); error == std::errc() && end == last) {
    return unsigned_integer;
  }
  double value = 0.0;
  if (const auto [end, error] = std::from_chars(text.data(), last, value); error == std::errc() && end == last) return value;
  if (text == "true" || text == "false") return text == "true";
  return text;
}
}  // namespace

nlohmann::json scenario_to_json(const Scenario& scenario) {
  nlohmann::json root = nlohmann::json::object();
  for (const Field& field : fields()) {
    std::string pointer = "/" + field.key;
    std::replace(pointer.begin(), pointer.end(), '.', '/');
    root[nlohmann::json::json_pointer(pointer)] = yaml_to_json(YAML::Load(field.show(scenario)));
  }
  return root;
}

std::vector<KeyDoc> scenario_keys() {
  const Scenario defaults;
  std::vector<KeyDoc> docs;
  for (const Field& field : fields()) docs.push_back({field.key, field.show(defaults), field.unit, field.meaning, field.range});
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
