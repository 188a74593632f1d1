#include "formation/io/scenario_file.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <functional>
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
      const std::string key = join_key(prefix, name);
      // yaml-cpp accepts a repeated key without a word (a lookup finds the first, iteration sees both);
      // a value set twice is a mistake.
      if (const auto [seen, added] = lines.try_emplace(key, line_of(entry.first)); !added) {
        fail(entry.first, key, "set twice (first on line " + std::to_string(seen->second) + ")");
      }
      if (std::find(known.begin(), known.end(), name) == known.end()) {
        const std::string suggestion = nearest_key(name, known);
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

/// One scenario key: how to read it, show it in the default file and put it in JSON.
struct Field {
  std::string key;
  std::string unit;
  std::string meaning;
  std::function<void(const YAML::Node&, Scenario&, Reader&)> read;
  std::function<std::string(const Scenario&)> show;  ///< YAML text of the value (flow style for lists)
};

template <class Access>
Field real(std::string key, std::string unit, std::string meaning, Access access) {
  return {key, std::move(unit), std::move(meaning),
          [key, access](const YAML::Node& node, Scenario& s, Reader& r) { access(s) = r.number(node, key); },
          [access](const Scenario& s) { Scenario copy = s; return number_text(access(copy)); }};
}

template <class Access>
Field integer(std::string key, std::string unit, std::string meaning, Access access) {
  return {key, std::move(unit), std::move(meaning),
          [key, access](const YAML::Node& node, Scenario& s, Reader& r) { access(s) = r.integer(node, key); },
          [access](const Scenario& s) { Scenario copy = s; return std::to_string(access(copy)); }};
}

template <class Access>
Field angle(std::string key, std::string meaning, Access access) {
  return {key, "deg", std::move(meaning),
          [key, access](const YAML::Node& node, Scenario& s, Reader& r) { access(s) = deg_to_rad(r.number(node, key)); },
          [access](const Scenario& s) { Scenario copy = s; return degrees_text(access(copy)); }};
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
            r.fail(node, key, "\"" + text + "\" is not one of " + Reader::join(known) +
                                  (suggestion.empty() ? "" : "; did you mean \"" + suggestion + "\"?"));
          },
          [access, name_of](const Scenario& s) { Scenario copy = s; return name_of(access(copy)); }};
}

template <class Access>
Field optional_real(std::string key, std::string unit, std::string meaning, Access access) {
  return {key, std::move(unit), std::move(meaning),
          [key, access](const YAML::Node& node, Scenario& s, Reader& r) {
            if (node.IsNull()) {
              access(s).reset();
            } else {
              access(s) = r.number(node, key);
            }
          },
          [access](const Scenario& s) { Scenario copy = s; return access(copy) ? number_text(*access(copy)) : std::string("null"); }};
}

template <class Access>
Field seed(std::string key, std::string meaning, Access access) {
  return {key, "", std::move(meaning),
          [key, access](const YAML::Node& node, Scenario& s, Reader& r) {
            if (!node.IsScalar()) r.fail(node, key, "expected a non-negative integer");
            try {
              if (node.Scalar().find('-') != std::string::npos) throw YAML::BadConversion(node.Mark());
              access(s) = node.as<std::uint64_t>();
            } catch (const YAML::Exception&) {
              r.fail(node, key, "expected a non-negative integer, got \"" + node.Scalar() + "\"");
            }
          },
          [access](const Scenario& s) { Scenario copy = s; return std::to_string(access(copy)); }};
}

/// A list of small mappings: `item_keys` are the keys each item may have, `read_item` fills one
/// element from a checked item, `show_item` prints one in YAML flow style.
template <class Element, class Access, class ReadItem, class ShowItem>
Field list(std::string key, std::string unit, std::string meaning, std::vector<std::string> item_keys, Access access,
           ReadItem read_item, ShowItem show_item) {
  return {key, std::move(unit), std::move(meaning),
          [=](const YAML::Node& node, Scenario& s, Reader& r) {
            if (node.IsNull()) {
              access(s).clear();
              return;
            }
            if (!node.IsSequence()) r.fail(node, key, "expected a list");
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
          }};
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
              if (node[i]["leader"]) follower.parent = r.text(node[i]["leader"], item + ".leader");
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
                                 kPathKindNames,
                                 [](Scenario& s) -> PathKind& { return s.leader.path; }));
    f.push_back(real("leader.max_speed", "m/s", "V_max of the trapezoidal profile", [](Scenario& s) -> double& { return s.leader.max_speed; }));
    f.push_back(real("leader.max_accel", "m/s^2", "a_max of the trapezoidal profile", [](Scenario& s) -> double& { return s.leader.max_accel; }));
    f.push_back(list<Waypoint>(
        "leader.waypoints", "", "[{x, y, heading_deg (optional)}] between start and goal (hermite, quintic)",
        {"x", "y", "heading_deg"}, [](Scenario& s) -> std::vector<Waypoint>& { return s.leader.waypoints; },
        [](const YAML::Node& item, const std::string& key, Reader& r) {
          Waypoint w;
          if (!item["x"] || !item["y"]) r.fail(item, key, "every waypoint needs x and y");
          w.x = r.number(item["x"], key + ".x");
          w.y = r.number(item["y"], key + ".y");
          if (item["heading_deg"]) w.heading = deg_to_rad(r.number(item["heading_deg"], key + ".heading_deg"));
          return w;
        },
        [](const Waypoint& w) {
          return "{x: " + number_text(w.x) + ", y: " + number_text(w.y) +
                 (w.heading ? ", heading_deg: " + degrees_text(*w.heading) : std::string()) + "}";
        }));
    f.push_back(choice<TimeScaling>("leader.time_scaling", "auto: slow the leader where a robot would break a wheel limit",
                                    kTimeScalingNames,
                                    [](Scenario& s) -> TimeScaling& { return s.leader.time_scaling; }));
    f.push_back(real("robot.wheel_base", "m", "l, distance between the wheels", [](Scenario& s) -> double& { return s.robot.wheel_base; }));
    f.push_back(real("robot.max_wheel_speed", "m/s", "limit of every wheel", [](Scenario& s) -> double& { return s.robot.max_wheel_speed; }));
    f.push_back(real("robot.max_wheel_accel", "m/s^2", "limit of every wheel", [](Scenario& s) -> double& { return s.robot.max_wheel_accel; }));
    f.push_back(real("robot.min_separation", "m", "a plan whose robots come closer is refused", [](Scenario& s) -> double& { return s.robot.min_separation; }));
    f.push_back(choice<FormationShape>(
        "formation.shape", "formation shape (custom: the followers list)",
        kFormationShapeNames,
        [](Scenario& s) -> FormationShape& { return s.formation.shape; }));
    f.push_back(real("formation.side", "m", "d, side of the triangle (eq 18, 20) and the diamond", [](Scenario& s) -> double& { return s.formation.side; }));
    f.push_back(real("formation.spacing", "m", "distance between neighbours: line, column, wedge, grid", [](Scenario& s) -> double& { return s.formation.spacing; }));
    f.push_back(integer("formation.count", "", "number of followers: line, column, wedge, grid", [](Scenario& s) -> int& { return s.formation.count; }));
    f.push_back(integer("formation.columns", "", "robots per row: grid", [](Scenario& s) -> int& { return s.formation.columns; }));
    f.push_back(followers_field());
    f.push_back(real("sim.dt", "s", "sampling and control step", [](Scenario& s) -> double& { return s.sim.dt; }));
    f.push_back(optional_real("sim.duration", "s", "simulated time (null: the plan's duration plus sim.settle_time)",
                              [](Scenario& s) -> std::optional<double>& { return s.sim.duration; }));
    f.push_back(real("sim.settle_time", "s", "simulated after the plan ends", [](Scenario& s) -> double& { return s.sim.settle_time; }));
    f.push_back(seed("sim.seed", "seeds every random generator: same seed, same outputs", [](Scenario& s) -> std::uint64_t& { return s.sim.seed; }));

    f.push_back(list<Eigen::Vector3d>(
        "uwb.anchors", "m", "fixed anchors [x, y, z]; at least 3, not all on one line",
        {}, [](Scenario& s) -> std::vector<Eigen::Vector3d>& { return s.uwb.anchors; },
        [](const YAML::Node& item, const std::string& key, Reader& r) {
          if (!item.IsSequence() || item.size() != 3) r.fail(item, key, "expected [x, y, z] in m");
          return Eigen::Vector3d(r.number(item[0], key + "[0]"), r.number(item[1], key + "[1]"), r.number(item[2], key + "[2]"));
        },
        [](const Eigen::Vector3d& a) { return "[" + number_text(a.x()) + ", " + number_text(a.y()) + ", " + number_text(a.z()) + "]"; }));
    f.push_back(real("uwb.tag_height", "m", "height of every robot's tag", [](Scenario& s) -> double& { return s.uwb.tag_height; }));
    f.push_back(real("uwb.range_noise_std", "m", "sigma of the Gaussian range noise", [](Scenario& s) -> double& { return s.uwb.range_noise_std; }));
    f.push_back(real("uwb.rate", "Hz", "ranging rate; leaders broadcast their state at this rate too", [](Scenario& s) -> double& { return s.uwb.rate; }));
    f.push_back(real("uwb.loss_probability", "", "chance that a range is lost", [](Scenario& s) -> double& { return s.uwb.loss_probability; }));
    f.push_back(real("uwb.outlier_probability", "", "chance that a range carries an NLOS bias", [](Scenario& s) -> double& { return s.uwb.outlier_probability; }));
    f.push_back(real("uwb.outlier_magnitude", "m", "an outlier adds a bias uniform in (0, this]", [](Scenario& s) -> double& { return s.uwb.outlier_magnitude; }));
    f.push_back(real("uwb.max_range", "m", "anchors farther than this give no range", [](Scenario& s) -> double& { return s.uwb.max_range; }));

    f.push_back(real("motor.resistance", "ohm", "nominal armature resistance", [](Scenario& s) -> double& { return s.motor.nominal.resistance; }));
    f.push_back(real("motor.inductance", "H", "nominal armature inductance", [](Scenario& s) -> double& { return s.motor.nominal.inductance; }));
    f.push_back(real("motor.torque_constant", "N m/A", "at the wheel shaft", [](Scenario& s) -> double& { return s.motor.nominal.torque_constant; }));
    f.push_back(real("motor.backemf_constant", "V s/rad", "at the wheel shaft", [](Scenario& s) -> double& { return s.motor.nominal.backemf_constant; }));
    f.push_back(real("motor.rotor_inertia", "kg m^2", "rotor and gearbox at the wheel shaft", [](Scenario& s) -> double& { return s.motor.nominal.rotor_inertia; }));
    f.push_back(real("motor.viscous_friction", "N m s/rad", "at the wheel shaft", [](Scenario& s) -> double& { return s.motor.nominal.viscous_friction; }));
    f.push_back(real("motor.wheel_radius", "m", "", [](Scenario& s) -> double& { return s.motor.nominal.wheel_radius; }));
    f.push_back(real("motor.max_voltage", "V", "supply rail; commands are clamped to it", [](Scenario& s) -> double& { return s.motor.nominal.max_voltage; }));
    f.push_back(real("motor.body_mass", "kg", "whole robot", [](Scenario& s) -> double& { return s.motor.body_mass; }));
    f.push_back(real("motor.yaw_inertia", "kg m^2", "about the vertical axis", [](Scenario& s) -> double& { return s.motor.yaw_inertia; }));
    for (const char* side : {"left", "right"}) {
      const std::string prefix = std::string("motor.") + side + "_mismatch.";
      const bool left = std::string(side) == "left";
      const auto mismatch = [left](Scenario& s) -> MotorMismatch& { return left ? s.motor.left_mismatch : s.motor.right_mismatch; };
      const std::string what = std::string("simulated ") + side + " motor's factor on the nominal ";
      f.push_back(real(prefix + "resistance", "", what + "resistance", [mismatch](Scenario& s) -> double& { return mismatch(s).resistance; }));
      f.push_back(real(prefix + "inductance", "", what + "inductance", [mismatch](Scenario& s) -> double& { return mismatch(s).inductance; }));
      f.push_back(real(prefix + "torque_constant", "", what + "torque constant", [mismatch](Scenario& s) -> double& { return mismatch(s).torque_constant; }));
      f.push_back(real(prefix + "backemf_constant", "", what + "back-EMF constant", [mismatch](Scenario& s) -> double& { return mismatch(s).backemf_constant; }));
      f.push_back(real(prefix + "rotor_inertia", "", what + "rotor inertia", [mismatch](Scenario& s) -> double& { return mismatch(s).rotor_inertia; }));
      f.push_back(real(prefix + "viscous_friction", "", what + "friction", [mismatch](Scenario& s) -> double& { return mismatch(s).viscous_friction; }));
    }

    f.push_back(real("pid.kp", "V/(m/s)", "wheel PID proportional gain", [](Scenario& s) -> double& { return s.pid.kp; }));
    f.push_back(real("pid.ki", "V/m", "integral gain", [](Scenario& s) -> double& { return s.pid.ki; }));
    f.push_back(real("pid.kd", "V s^2/m", "derivative gain, on the measurement", [](Scenario& s) -> double& { return s.pid.kd; }));
    f.push_back(real("pid.derivative_filter_time", "s", "first-order filter of the derivative", [](Scenario& s) -> double& { return s.pid.derivative_filter_time; }));
    f.push_back(real("pid.antiwindup_gain", "1/s", "back-calculation gain", [](Scenario& s) -> double& { return s.pid.antiwindup_gain; }));
    f.push_back(real("pid.setpoint_weight", "", "weight of the setpoint in the proportional term", [](Scenario& s) -> double& { return s.pid.setpoint_weight; }));

    f.push_back(choice<ControlMode>("control.mode", "closed_loop: feedback on the estimated pose; open_loop: the paper's",
                                    kControlModeNames,
                                    [](Scenario& s) -> ControlMode& { return s.control.mode; }));
    f.push_back(real("control.k_x", "1/s", "Kanayama along-track gain", [](Scenario& s) -> double& { return s.control.gains.k_x; }));
    f.push_back(real("control.k_y", "1/m^2", "Kanayama cross-track gain", [](Scenario& s) -> double& { return s.control.gains.k_y; }));
    f.push_back(real("control.k_theta", "1/m", "Kanayama heading gain", [](Scenario& s) -> double& { return s.control.gains.k_theta; }));
    f.push_back(choice<WheelControlMode>("control.wheels", "pid, or feedforward_only (the paper's \"without PID\")",
                                         kWheelControlModeNames,
                                         [](Scenario& s) -> WheelControlMode& { return s.wheels; }));
    f.push_back(real("control.odometry_noise", "m/s", "sigma of each wheel encoder's speed", [](Scenario& s) -> double& { return s.sim.odometry_noise; }));
    f.push_back(real("control.leader_timeout", "s", "without a leader state for this long, a follower brakes to a stop", [](Scenario& s) -> double& { return s.control.leader_timeout; }));
    f.push_back(real("control.max_decel", "m/s^2", "braking when the leader is lost", [](Scenario& s) -> double& { return s.control.max_decel; }));
    f.push_back(real("control.open_loop_min_chord", "m", "open_loop: differentiate desired positions over chords at least this long", [](Scenario& s) -> double& { return s.control.open_loop_min_chord; }));

    f.push_back(real("ekf.speed_noise_std", "m/s", "odometry speed noise the filter assumes", [](Scenario& s) -> double& { return s.ekf.speed_noise_std; }));
    f.push_back(real("ekf.yaw_rate_noise_std", "rad/s", "odometry turn-rate noise the filter assumes", [](Scenario& s) -> double& { return s.ekf.yaw_rate_noise_std; }));
    f.push_back(real("ekf.initial_position_std", "m", "how well each robot knows its start position", [](Scenario& s) -> double& { return s.ekf.initial_position_std; }));
    f.push_back(real("ekf.initial_heading_std", "rad", "how well each robot knows its start heading", [](Scenario& s) -> double& { return s.ekf.initial_heading_std; }));
    f.push_back(real("ekf.gate", "", "chi-square gate on a UWB fix's innovation (2 dof)", [](Scenario& s) -> double& { return s.ekf.gate; }));

    f.push_back(list<PushFault>(
        "faults.pushes", "", "[{robot, time (s), dx, dy (m)}]: a robot displaced at a time", {"robot", "time", "dx", "dy"},
        [](Scenario& s) -> std::vector<PushFault>& { return s.faults.pushes; },
        [](const YAML::Node& item, const std::string& key, Reader& r) {
          PushFault push;
          if (!item["robot"]) r.fail(item, key + ".robot", "every push names a robot");
          push.robot = r.text(item["robot"], key + ".robot");
          if (item["time"]) push.time = r.number(item["time"], key + ".time");
          if (item["dx"]) push.displacement.x() = r.number(item["dx"], key + ".dx");
          if (item["dy"]) push.displacement.y() = r.number(item["dy"], key + ".dy");
          return push;
        },
        [](const PushFault& p) {
          return "{robot: " + p.robot + ", time: " + number_text(p.time) + ", dx: " + number_text(p.displacement.x()) +
                 ", dy: " + number_text(p.displacement.y()) + "}";
        }));
    f.push_back(list<AnchorFailure>(
        "faults.anchor_failures", "", "[{anchor (index), time (s)}]: an anchor stops answering", {"anchor", "time"},
        [](Scenario& s) -> std::vector<AnchorFailure>& { return s.faults.anchor_failures; },
        [](const YAML::Node& item, const std::string& key, Reader& r) {
          AnchorFailure failure;
          if (!item["anchor"]) r.fail(item, key + ".anchor", "every anchor failure names an anchor index");
          const int anchor = r.integer(item["anchor"], key + ".anchor");
          if (anchor < 0) r.fail(item["anchor"], key + ".anchor", std::to_string(anchor) + " must be at least 0");
          failure.anchor = static_cast<std::size_t>(anchor);
          if (item["time"]) failure.time = r.number(item["time"], key + ".time");
          return failure;
        },
        [](const AnchorFailure& a) { return "{anchor: " + std::to_string(a.anchor) + ", time: " + number_text(a.time) + "}"; }));
    f.push_back(list<OutlierBurst>(
        "faults.outliers", "", "[{start, end (s), probability}]: a burst of range outliers", {"start", "end", "probability"},
        [](Scenario& s) -> std::vector<OutlierBurst>& { return s.faults.outliers; },
        [](const YAML::Node& item, const std::string& key, Reader& r) {
          OutlierBurst burst;
          if (item["start"]) burst.start = r.number(item["start"], key + ".start");
          if (item["end"]) burst.end = r.number(item["end"], key + ".end");
          if (item["probability"]) burst.probability = r.number(item["probability"], key + ".probability");
          return burst;
        },
        [](const OutlierBurst& b) {
          return "{start: " + number_text(b.start) + ", end: " + number_text(b.end) + ", probability: " + number_text(b.probability) + "}";
        }));
    f.push_back(real("faults.recovery_tolerance", "m", "recovered once the error is back within this", [](Scenario& s) -> double& { return s.faults.recovery_tolerance; }));
    f.push_back(real("faults.recovery_hold", "s", "... and stays there this long", [](Scenario& s) -> double& { return s.faults.recovery_hold; }));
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
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error == std::errc() && end == text.data() + text.size()) return value;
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
  for (const Field& field : fields()) docs.push_back({field.key, field.show(defaults), field.unit, field.meaning});
  return docs;
}

}  // namespace formation::io
