#pragma once
// The swarm benchmarks' scenario: a grid formation of `robots` (the leader and robots − 1 followers, as
// square as it fits, 3 m apart) behind a leader that drives 56 m straight in 60 s. Straight so that the
// plan is drivable at any width; 60 s of robot time, as the figures quoted for ARGoS and Stage. The rows
// a benchmark writes are its own (bench_run: every robot's at 1 Hz).

#include <sys/resource.h>

#include <cmath>
#include <cstddef>
#include <string>

#include "formation/sim/scenario.hpp"

namespace formation::bench {

inline Scenario grid_scenario(std::size_t robots) {
  Scenario scenario;
  scenario.leader.start = {0.0, 0.0, 0.0};
  scenario.leader.goal = {56.0, 0.0, 0.0};
  scenario.formation.shape = FormationShape::grid;
  scenario.formation.count = static_cast<int>(robots - 1);
  scenario.formation.columns = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(robots - 1))));
  scenario.formation.spacing = 3.0;
  scenario.sim.duration = 60.0;
  // The 10 000-robot grid's far rows are 300 m from the room's anchors: every robot gets a fix.
  scenario.uwb.max_range = 1000.0;
  return scenario;
}

/// The same robots on the same places, but as one chain: each follows the one before it, the chain
/// snaking through grid_scenario's rows (each robot `spacing` beside or behind its leader), so that the
/// two differ only in the depth of their tree (robots − 1 levels here, one there).
inline Scenario chain_scenario(std::size_t robots) {
  Scenario scenario = grid_scenario(robots);
  scenario.formation.shape = FormationShape::custom;
  const auto columns = static_cast<std::size_t>(scenario.formation.columns);
  const double spacing = scenario.formation.spacing;
  const auto place = [&](std::size_t k) {
    const std::size_t row = k / columns;
    const std::size_t column = row % 2 == 0 ? k % columns : columns - 1 - k % columns;
    return Eigen::Vector2d(-spacing * static_cast<double>(row), -spacing * static_cast<double>(column));
  };
  for (std::size_t k = 1; k < robots; ++k) {
    // Straight ahead, every frame keeps the leader's heading: the offset in the leader's frame is the world's.
    scenario.formation.followers.push_back({"c" + std::to_string(k), place(k) - place(k - 1),
                                            k == 1 ? std::string(kLeaderName) : "c" + std::to_string(k - 1)});
  }
  return scenario;
}

/// The process's peak resident memory so far, MB.
inline double peak_memory_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;
}

}  // namespace formation::bench
