#pragma once
// What a run writes, not what it simulates: which rows plan.csv and robots.csv hold, the scenario file's
// output keys. Nothing below io reads it; row_selection (run_files.hpp) turns it into the rows of a plan.

#include <string>
#include <vector>

#include "formation/core/parameters.hpp"
#include "formation/sim/scenario.hpp"

namespace formation::io {

/// Which rows plan.csv and robots.csv hold; the summary and plan.json are always complete.
struct OutputParams {
  double rate{0.0};                 ///< Hz of the rows written; 0: every sim.dt sample
  std::vector<std::string> robots;  ///< the robots whose rows are written; empty: all

  static const std::vector<Key<OutputParams>>& keys();
  /// The keys' ranges and a robot listed twice.
  void validate(const std::string& prefix = "output") const;
  /// What needs the scenario too: every robot named is a robot of its formation (known without planning),
  /// and at most one row per sim.dt step. Throws ParameterError naming output.robots[i] or output.rate.
  void validate_for(const Scenario& scenario, const std::string& prefix = "output") const;
};

}  // namespace formation::io
