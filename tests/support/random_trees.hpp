#pragma once
// Random trees of followers for the planning tests: seeded, each follower listed after its parent.

#include <cmath>
#include <cstddef>
#include <random>
#include <string>
#include <vector>

#include "formation/planning/formation_shape.hpp"

namespace formation::test_support {

/// `count` followers at most `depth` levels below the leader, each with a random parent among the leader and
/// the followers before it, at an offset (x, y) with y uniform in [−spread, spread] and x behind its parent
/// by spread/2 plus up to spread more.
inline std::vector<FollowerSpec> random_tree(std::mt19937& random, std::size_t count, std::size_t depth,
                                             double spread) {
  std::vector<FollowerSpec> followers;
  std::vector<std::size_t> level{0};  // by robot: the leader, then each follower
  std::uniform_real_distribution<double> offset(-spread, spread);
  for (std::size_t i = 0; i < count; ++i) {
    std::size_t parent = 0;
    do {
      parent = std::uniform_int_distribution<std::size_t>(0, followers.size())(random);
    } while (level[parent] >= depth);
    followers.push_back({"f" + std::to_string(i),
                         {-spread / 2.0 - std::abs(offset(random)), offset(random)},
                         parent == 0 ? std::string(kLeaderName) : followers[parent - 1].name});
    level.push_back(level[parent] + 1);
  }
  return followers;
}

}  // namespace formation::test_support
