#include "formation/io/output_params.hpp"

#include <algorithm>
#include <unordered_set>

#include "formation/core/validation.hpp"
#include "formation/planning/formation_shape.hpp"

namespace formation::io {

const std::vector<Key<OutputParams>>& OutputParams::keys() {
  using P = OutputParams;
  static const std::vector<Key<P>> keys = [] {
    std::vector<Key<P>> k{
        real_key<P>("rate", "Hz", "rows per second of plan.csv and robots.csv (0: every sim.dt sample)",
                    bounds(0.0, 1e5, "at most 1/sim.dt"), &P::rate),
        // Every robot of the largest formation: its followers and the leader.
        list_key<P>("robots", "", "robots whose rows plan.csv and robots.csv hold: all, or a list of names",
                    kMaxFollowers + 1, "", &P::robots),
    };
    k.back().range_text = "all, or at most " + std::to_string(kMaxFollowers + 1) + " names";
    return k;
  }();
  return keys;
}

void OutputParams::validate(const std::string& prefix) const {
  validate_keys(*this, prefix, keys());
  for (std::size_t i = 0; i < robots.size(); ++i) {
    const std::string key = join_key(prefix, "robots") + "[" + std::to_string(i) + "]";
    if (std::find(robots.begin(), robots.begin() + static_cast<std::ptrdiff_t>(i), robots[i]) !=
        robots.begin() + static_cast<std::ptrdiff_t>(i)) {
      throw ParameterError(key, robots[i] + " is listed twice");
    }
  }
}

void OutputParams::validate_for(const Scenario& scenario, const std::string& prefix) const {
  if (!robots.empty()) {
    std::unordered_set<std::string> names{std::string(kLeaderName)};
    for (const FollowerSpec& follower : formation_followers(scenario.formation)) names.insert(follower.name);
    for (std::size_t i = 0; i < robots.size(); ++i) {
      if (!names.contains(robots[i])) {
        throw ParameterError(join_key(prefix, "robots") + "[" + std::to_string(i) + "]",
                             robots[i] + " is not a robot of the formation");
      }
    }
  }
  if (rate * scenario.sim.dt > 1.0 + 1e-9) {
    throw ParameterError(join_key(prefix, "rate"), format_value(rate) +
                                                       " Hz is more than one row per sim.dt step: at most " +
                                                       format_value(1.0 / scenario.sim.dt) + " Hz");
  }
}

}  // namespace formation::io
