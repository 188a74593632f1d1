#pragma once
// Bitwise equality of doubles: where a value computed once stands in for one computed again, only the very
// same inputs may share it (NaNs of one pattern are equal, 0.0 and −0.0 are not).

#include <bit>
#include <cstdint>

namespace formation {

/// Whether a and b have the same bits.
[[nodiscard]] constexpr bool same_bits(double a, double b) noexcept {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

}  // namespace formation
