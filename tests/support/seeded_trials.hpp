// The frame of the property tests: seeded random trials, each one's failures traced with its number.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string>

namespace formation::test_support {

/// Calls check(rng, trial) for trial = 0 … trials − 1, all drawing from one generator seeded with `seed`, so
/// that a failing trial is reproduced by its seed and number.
template <typename Check>
void for_seeded_trials(std::uint64_t seed, int trials, Check&& check) {
  std::mt19937_64 rng(seed);
  for (int trial = 0; trial < trials; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    check(rng, trial);
  }
}

}  // namespace formation::test_support
