#pragma once
// What the MCAP writer and reader share of the format (https://mcap.dev/spec): the opcodes, the magic and
// the CRC-32 that records and chunks carry.

#include <zlib.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string_view>

namespace formation::record::mcap {

// The spec's opcodes (https://mcap.dev/spec#records).
enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

inline constexpr std::string_view kMagic{"\x89MCAP0\r\n", 8};

/// zlib's CRC-32 of `size` bytes continued from `crc`, in pieces that fit zlib's length type.
inline std::uint32_t crc32_of(std::uint32_t crc, const char* data, std::size_t size) {
  while (size > 0) {
    const auto piece = static_cast<uInt>(std::min<std::size_t>(size, std::numeric_limits<uInt>::max()));
    crc = static_cast<std::uint32_t>(::crc32(crc, reinterpret_cast<const Bytef*>(data), piece));
    data += piece;
    size -= piece;
  }
  return crc;
}

}  // namespace formation::record::mcap
