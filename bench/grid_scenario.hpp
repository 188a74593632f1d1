#pragma once
// The swarm benchmarks' scenario: a grid formation of `robots` (the leader and robots − 1 followers, as
// square as it fits, 3 m apart) behind a leader that drives 56 m straight in 60 s. Straight so that the
// plan is drivable at any width; 60 s of robot time, as the figures quoted for ARGoS and Stage. The rows
// a benchmark writes are its own (bench_run: every robot's at 1 Hz).

#include <sys/resource.h>

#include <cmath>
#include <cstddef>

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
  return scenario;
}

/// The process's peak resident memory so far, MB.
inline double peak_memory_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;
}

}  // namespace formation::bench
