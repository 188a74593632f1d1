#pragma once
// A reader of MCAP files (https://mcap.dev/spec, format version 0), the counterpart of mcap_writer.hpp:
// it reads the file from start to end, record by record, and hands on its channels and messages in file
// order, messages inside chunks (zstd-compressed or uncompressed) included. Every CRC the file fills in is
// checked (each chunk's, the data section's, the summary's), every length against what contains it, and
// a file that breaks the specification or a limit below is refused with `file: offset N: what is wrong`.
// Records the reader does not need (indexes, attachments, metadata, the summary's copies) are skipped.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <span>
#include <stdexcept>
#include <string>

namespace formation::record {

/// A file refused: what() is `file: offset N: what is wrong` (the offset of the record in the file).
class McapReadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A record's content, and a chunk's uncompressed records, may be at most this long (256 MiB): the
/// writer's chunks are at most 64 MiB of messages plus one message of at most 64 MiB.
inline constexpr std::uint64_t kMaxMcapRecordBytes = std::uint64_t{256} << 20U;

struct McapChannel {
  std::uint16_t id{0};
  std::string topic;
  std::string message_encoding;
  std::string schema_name;      ///< empty for schema 0 (none)
  std::string schema_encoding;  ///< empty for schema 0
  std::map<std::string, std::string> metadata;
};

struct McapMessage {
  std::uint16_t channel{0};
  std::uint32_t sequence{0};
  std::uint64_t log_time{0};      ///< ns
  std::uint64_t publish_time{0};  ///< ns
  std::span<const std::byte> data;  ///< valid during the callback only
  std::uint64_t offset{0};          ///< of the message's record, or of the chunk that holds it
};

/// What the reader hands on: each channel once, when its record is first met, and every message of the
/// data section in file order. A callback may throw McapReadError (through read_mcap) to refuse a message.
struct McapVisitor {
  std::function<void(const McapChannel&)> channel;
  std::function<void(const McapChannel&, const McapMessage&)> message;
};

/// Reads `path` whole. Throws McapReadError for a file that cannot be read, that is not MCAP, is
/// truncated, has a CRC that does not match, a length beyond what holds it or kMaxMcapRecordBytes, a
/// chunk compressed other than with zstd or not at all, or a message on a channel not defined before it.
void read_mcap(const std::filesystem::path& path, const McapVisitor& visitor);

/// The error message of read_mcap: `file: offset N: what`.
[[nodiscard]] std::string mcap_error_text(const std::filesystem::path& path, std::uint64_t offset,
                                          const std::string& what);

}  // namespace formation::record
