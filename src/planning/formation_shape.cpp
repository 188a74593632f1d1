#include "formation/planning/formation_shape.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "formation/core/validation.hpp"

namespace formation {
namespace {

// The name is not repeated: it may hold anything, newlines included.
void require_robot_name(const std::string& key, const std::string& name) {
  if (!is_robot_name(name)) {
    throw ParameterError(key, "is not a robot name: " + std::string(kRobotNameRule));
  }
}

// formation.narrow: a named shape or a list of places, declared as a list key of the places.
Key<FormationParams> narrow_key() {
  Key<FormationParams> k = make_key<FormationParams>(
      "narrow", KeyKind::list, "column | line | list",
      "the shape reshape: auto changes to: column, line or [[x, y], ...] one place per follower of the leader");
  k.max_items = kMaxReshapeFollowers;
  k.range_text = "at most " + std::to_string(kMaxReshapeFollowers) + " places in " + kOffset.text() + " m";
  k.size = [](const FormationParams& p) { return p.narrow.places.size(); };
  return k;
}

void validate_shape(const ShapeSpec& shape, const std::string& key) {
  if (shape.kind != ShapeSpec::Kind::listed) return;
  if (shape.places.empty()) throw ParameterError(key, "a listed shape needs at least one place");
  for (std::size_t j = 0; j < shape.places.size(); ++j) {
    const std::string place = key + "[" + std::to_string(j) + "]";
    require_within(place + "[0]", shape.places[j].x(), kOffset, "m");
    require_within(place + "[1]", shape.places[j].y(), kOffset, "m");
  }
}

}  // namespace

bool is_robot_name(std::string_view name) {
  const auto letter = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); };
  const auto digit = [](char c) { return c >= '0' && c <= '9'; };
  if (name.empty() || name.size() > kMaxRobotNameLength || !letter(name.front())) return false;
  for (const char c : name) {
    if (!letter(c) && !digit(c) && c != '_') return false;
  }
  return true;
}

std::string to_string(FormationShape shape) { return enum_name<FormationShape>(kFormationShapeNames, shape); }

std::string to_string(ReshapeMode mode) { return enum_name<ReshapeMode>(kReshapeModeNames, mode); }

const std::vector<Key<FormationParams>>& FormationParams::keys() {
  using P = FormationParams;
  static const std::vector<Key<P>> keys{
      choice_key<P, FormationShape>("shape", "formation shape (custom: the followers list)", kFormationShapeNames,
                                    &P::shape),
      real_key<P>("side", "m", "d, side of the triangle (eq 18, 20) and the diamond", positive(1e-3, 1e4), &P::side),
      real_key<P>("spacing", "m", "distance between neighbours: line, column, wedge, grid", positive(1e-3, 1e4),
                  &P::spacing),
      integer_key<P>("count", "number of followers: line, column, wedge, grid", within(1.0, kMaxCount), &P::count),
      integer_key<P>("columns", "robots per row: grid", bounds(1.0, 1e4), &P::columns),
      list_key<P>("followers", "list",
                  "custom shape: [{name, x, y, leader}] offsets in m in the leader's frame (x forward, y left)",
                  kMaxFollowers,
                  "x, y in " + kOffset.text() + " m; name, leader: a letter, then letters, digits or _, at most " +
                      std::to_string(kMaxRobotNameLength) + " characters",
                  &P::followers),
      list_key<P>("transitions", "list",
                  "changes of shape along the leader's path: [{at_s | at_waypoint, shape}], each starting when the "
                  "leader reaches arc length at_s (m) or leader.waypoints[at_waypoint]; shape: formation (back to "
                  "formation.shape), column, line, or [[x, y], ...] one place per follower of the leader",
                  kMaxTransitions, "at_s in [0, 1e6] m; places in " + kOffset.text() + " m", &P::transitions),
      real_key<P>("transition_time", "s", "how long a transition takes (a quintic in time, at rest at both ends)",
                  positive(0.1, 1e4), &P::transition_time),
      choice_key<P, ReshapeMode>("reshape",
                                 "auto: change to formation.narrow where the shape would clip an obstacle and the "
                                 "narrow one would not, and back after it",
                                 kReshapeModeNames, &P::reshape),
      narrow_key(),
  };
  return keys;
}

void FormationParams::validate(const std::string& prefix) const {
  // Every size is checked, also those the shape does not use: a wrong value is never silently ignored.
  validate_keys(*this, prefix, keys());
  for (std::size_t i = 0; i < transitions.size(); ++i) {
    const TransitionSpec& transition = transitions[i];
    const std::string key = join_key(prefix, "transitions[" + std::to_string(i) + "]");
    if (transition.at_s.has_value() == transition.at_waypoint.has_value()) {
      throw ParameterError(key, "give at_s (m along the leader's path) or at_waypoint, one of them");
    }
    if (transition.at_s) require_within(key + ".at_s", *transition.at_s, bounds(0.0, kCoordinate.max), "m");
    validate_shape(transition.shape, key + ".shape");
  }
  if (narrow.kind == ShapeSpec::Kind::formation) {
    throw ParameterError(join_key(prefix, "narrow"), "must be column, line or a list of places");
  }
  validate_shape(narrow, join_key(prefix, "narrow"));
  if (reshape == ReshapeMode::automatic && !transitions.empty()) {
    throw ParameterError(join_key(prefix, "reshape"),
                         "auto plans the transitions itself; give formation.transitions or reshape: auto, not both");
  }
  if (shape != FormationShape::custom) return;
  if (followers.empty())
    throw ParameterError(join_key(prefix, "followers"), "a custom formation needs at least one follower");
  for (std::size_t i = 0; i < followers.size(); ++i) {
    const std::string key = join_key(prefix, "followers[" + std::to_string(i) + "]");
    if (followers[i].name.empty()) throw ParameterError(key + ".name", "must not be empty");
    require_robot_name(key + ".name", followers[i].name);
    if (followers[i].parent != kLeaderName) require_robot_name(key + ".leader", followers[i].parent);
    require_within(key + ".x", followers[i].offset.x(), kOffset, "m");
    require_within(key + ".y", followers[i].offset.y(), kOffset, "m");
    if (followers[i].offset.norm() == 0.0 && followers[i].parent == "leader") {
      throw ParameterError(key, "offset (0, 0) puts " + followers[i].name + " on top of its leader");
    }
  }
  static_cast<void>(order_parents_first(followers, join_key(prefix, "followers")));
}

std::vector<FollowerSpec> order_parents_first(const std::vector<FollowerSpec>& followers, const std::string& prefix) {
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < followers.size(); ++i) {
    const std::string key = prefix + "[" + std::to_string(i) + "].name";
    if (followers[i].name == kLeaderName) throw ParameterError(key, "\"leader\" is the name of the formation's leader");
    if (followers[i].name == kWorldProcessName) {
      throw ParameterError(key, "\"world\" is the name of the distributed runtime's world process");
    }
    if (!index.emplace(followers[i].name, i).second) {
      throw ParameterError(key, "\"" + followers[i].name + "\" is used by more than one follower");
    }
  }
  for (std::size_t i = 0; i < followers.size(); ++i) {
    if (followers[i].parent != kLeaderName && !index.contains(followers[i].parent)) {
      throw ParameterError(prefix + "[" + std::to_string(i) + "].leader",
                           "\"" + followers[i].parent + "\" is not a robot of this formation");
    }
  }
  // The order of passes over the list that each place every follower whose leader is placed: follower i
  // comes in its leader's pass if its leader is listed before it, in the next one otherwise. Each follower's
  // pass is found once, by walking up to a known one, in O(followers) however deep the tree.
  constexpr std::size_t kUnknown = 0;
  constexpr std::size_t kOnWalk = std::numeric_limits<std::size_t>::max();
  constexpr std::size_t kInCycle = kOnWalk - 1;  // a cycle, or below one
  std::vector<std::size_t> pass(followers.size(), kUnknown);
  std::vector<std::size_t> walk;
  const std::size_t leader = followers.size();  // where a walk ends at the leader
  for (std::size_t i = 0; i < followers.size(); ++i) {
    std::size_t at = i;
    while (pass[at] == kUnknown) {
      walk.push_back(at);
      pass[at] = kOnWalk;
      if (followers[at].parent == kLeaderName) {
        at = leader;
        break;
      }
      at = index.at(followers[at].parent);
    }
    // The leader is placed before the first pass, and listed before every follower.
    std::size_t above = at == leader ? 1 : pass[at];
    const bool cycle = at != leader && (above == kOnWalk || above == kInCycle);
    while (!walk.empty()) {
      const std::size_t j = walk.back();
      walk.pop_back();
      if (cycle) {
        pass[j] = kInCycle;
        continue;
      }
      const bool leader_first = followers[j].parent == kLeaderName || index.at(followers[j].parent) < j;
      pass[j] = leader_first ? above : above + 1;
      above = pass[j];
    }
  }
  std::string cycle;
  for (const FollowerSpec& follower : followers) {
    if (pass[index.at(follower.name)] == kInCycle) cycle += (cycle.empty() ? "" : ", ") + follower.name;
  }
  if (!cycle.empty()) {
    throw ParameterError(prefix,
                         "the leaders of " + cycle + " form a cycle: every chain of leaders must end at \"leader\"");
  }
  std::vector<std::size_t> order(followers.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return pass[a] < pass[b]; });
  std::vector<FollowerSpec> ordered;
  ordered.reserve(followers.size());
  for (const std::size_t i : order) ordered.push_back(followers[i]);
  return ordered;
}

std::vector<FollowerSpec> formation_followers(const FormationParams& params) {
  params.validate();
  const double half_sqrt3 = std::sqrt(3.0) / 2.0;
  std::vector<FollowerSpec> followers;
  const auto add = [&](std::string name, double x, double y) {
    followers.push_back({std::move(name), {x, y}, "leader"});
  };
  const auto numbered = [](const char* stem, int k) { return std::string(stem) + std::to_string(k); };
  switch (params.shape) {
    case FormationShape::triangle:
      add("left", -params.side * half_sqrt3, params.side / 2.0);
      add("right", -params.side * half_sqrt3, -params.side / 2.0);
      break;
    case FormationShape::diamond:
      add("left", -params.side * half_sqrt3, params.side / 2.0);
      add("right", -params.side * half_sqrt3, -params.side / 2.0);
      add("rear", -2.0 * params.side * half_sqrt3, 0.0);
      break;
    case FormationShape::line:
      for (int k = 1; k <= params.count; ++k) {
        const double side = (k % 2 == 1) ? 1.0 : -1.0;
        add(numbered("f", k), 0.0, side * params.spacing * ((k + 1) / 2));
      }
      break;
    case FormationShape::column:
      for (int k = 1; k <= params.count; ++k) add(numbered("f", k), -params.spacing * k, 0.0);
      break;
    case FormationShape::wedge:
      // Each arm runs back at 30° from the leader's axis, `spacing` between neighbours on an arm.
      for (int k = 1; k <= params.count; ++k) {
        const int rank = (k + 1) / 2;
        const double side = (k % 2 == 1) ? 1.0 : -1.0;
        add(numbered("f", k), -params.spacing * rank * half_sqrt3, side * params.spacing * rank / 2.0);
      }
      break;
    case FormationShape::grid:
      // Row 0 holds the leader at its centre column; the followers fill the other slots row by row.
      for (int k = 1; k <= params.count; ++k) {
        const int leader_slot = (params.columns - 1) / 2;
        const int slot = (k - 1 < leader_slot) ? k - 1 : k;
        const int row = slot / params.columns;
        const int column = slot % params.columns;
        const double lateral = static_cast<double>(leader_slot - column) * params.spacing;
        add(numbered("f", k), -row * params.spacing, lateral);
      }
      break;
    case FormationShape::custom: return order_parents_first(params.followers);
  }
  return followers;
}

}  // namespace formation
