#include "formation/planning/formation_shape.hpp"

#include <cmath>
#include <map>
#include <set>

#include "formation/core/validation.hpp"

namespace formation {
namespace {

// The limits the scenario file's key table documents (src/io/scenario_file.cpp), checked here too for
// parameters built in code.
constexpr double kMaxSize = 1e4;         // m: side, spacing, and a custom follower's offset
constexpr double kMinSize = 1e-3;        // m: the smallest side and spacing
constexpr int kMaxColumns = 10000;
constexpr int kMaxCount = 50000;  // followers of a generated shape: a swarm this size plans in seconds
constexpr std::size_t kMaxFollowers = 10000;

// The name is not repeated: it may hold anything, newlines included.
void require_robot_name(const std::string& key, const std::string& name) {
  if (!is_robot_name(name)) {
    throw ParameterError(key, "is not a robot name: " + std::string(kRobotNameRule));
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

void FormationParams::validate(const std::string& prefix) const {
  // Every size is checked, also those the shape does not use: a wrong value is never silently ignored.
  require_positive(join_key(prefix, "side"), side);
  require_positive(join_key(prefix, "spacing"), spacing);
  require_in_range(join_key(prefix, "side"), side, kMinSize, kMaxSize);
  require_in_range(join_key(prefix, "spacing"), spacing, kMinSize, kMaxSize);
  if (count < 1 || count > kMaxCount) {
    throw ParameterError(join_key(prefix, "count"), std::to_string(count) + " must be within [1, " + std::to_string(kMaxCount) + "]");
  }
  if (columns < 1) throw ParameterError(join_key(prefix, "columns"), std::to_string(columns) + " must be at least 1");
  if (columns > kMaxColumns) {
    throw ParameterError(join_key(prefix, "columns"), std::to_string(columns) + " must be at most " + std::to_string(kMaxColumns));
  }
  if (shape != FormationShape::custom) return;
  if (followers.empty()) throw ParameterError(join_key(prefix, "followers"), "a custom formation needs at least one follower");
  if (followers.size() > kMaxFollowers) {
    throw ParameterError(join_key(prefix, "followers"), std::to_string(followers.size()) + " items given, at most " +
                                                            std::to_string(kMaxFollowers) + " are allowed");
  }
  for (std::size_t i = 0; i < followers.size(); ++i) {
    const std::string key = join_key(prefix, "followers[" + std::to_string(i) + "]");
    if (followers[i].name.empty()) throw ParameterError(key + ".name", "must not be empty");
    require_robot_name(key + ".name", followers[i].name);
    if (followers[i].parent != kLeaderName) require_robot_name(key + ".leader", followers[i].parent);
    require_finite(key + ".x", followers[i].offset.x());
    require_finite(key + ".y", followers[i].offset.y());
    require_in_range(key + ".x", followers[i].offset.x(), -kMaxSize, kMaxSize);
    require_in_range(key + ".y", followers[i].offset.y(), -kMaxSize, kMaxSize);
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
  std::vector<FollowerSpec> ordered;
  std::set<std::string> placed{std::string(kLeaderName)};
  // Repeatedly place every follower whose leader is placed; a pass that places nothing means a cycle.
  while (ordered.size() < followers.size()) {
    const std::size_t before = ordered.size();
    for (const FollowerSpec& follower : followers) {
      if (!placed.contains(follower.name) && placed.contains(follower.parent)) {
        ordered.push_back(follower);
        placed.insert(follower.name);
      }
    }
    if (ordered.size() == before) {
      std::string cycle;
      for (const FollowerSpec& follower : followers) {
        if (!placed.contains(follower.name)) cycle += (cycle.empty() ? "" : ", ") + follower.name;
      }
      throw ParameterError(prefix, "the leaders of " + cycle + " form a cycle: every chain of leaders must end at \"leader\"");
    }
  }
  return ordered;
}

std::vector<FollowerSpec> formation_followers(const FormationParams& params) {
  params.validate();
  const double half_sqrt3 = std::sqrt(3.0) / 2.0;
  std::vector<FollowerSpec> followers;
  const auto add = [&](std::string name, double x, double y) { followers.push_back({std::move(name), {x, y}, "leader"}); };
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
