#pragma once
// A writer of MCAP files (https://mcap.dev/spec, format version 0), written against the published
// specification because no MCAP C++ library is packaged in Debian. It writes what rosbag2's MCAP storage
// writes and what Foxglove and @mcap/core read quickly: the header, schemas and channels, messages in
// zstd-compressed chunks (libzstd) each followed by its message indexes, then a summary section
// (schemas, channels, statistics, chunk indexes), summary offsets and the footer, with every CRC (zlib's
// CRC-32) filled in. Nothing here knows about DDS or ROS 2 beyond the profile string.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace formation::record {

/// The file cannot be created or written: "what (path): reason".
class McapError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct McapWriterOptions {
  std::string profile{"ros2"};
  std::string library{"formation"};
  /// Uncompressed bytes of messages after which a chunk is closed (rosbag2's default: 1 MiB).
  std::size_t chunk_size{1U << 20U};
  int zstd_level{3};  ///< libzstd's default level
  std::string compression{"zstd"};  ///< of the chunks: "zstd", or "" for none

  /// Throws McapError naming the field: chunk_size in [1 KiB, 64 MiB], zstd_level in [1, 19], compression
  /// "zstd" or "".
  void validate() const;
};

/// One message's payload may be at most this long (64 MiB): a larger one is refused by write().
inline constexpr std::size_t kMaxMcapMessageBytes = std::size_t{64} << 20U;

/// Writes one MCAP file. Schemas and channels are registered first (their records go into the data
/// section as they are added); messages then go into chunks; close() writes the summary.
class McapWriter {
 public:
  /// Creates (truncates) `path` and writes the magic and the header. Throws McapError when the file
  /// cannot be created, and for invalid options.
  McapWriter(const std::filesystem::path& path, McapWriterOptions options);
  /// Closes the file if close() was not called (a failure then is lost: call close() to see it).
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// A schema (id from 1). Throws McapError after close() or beyond 65535 schemas.
  std::uint16_t add_schema(std::string_view name, std::string_view encoding, std::string_view data);
  /// A channel on `schema` (0: none) with its metadata (id from 0). Throws McapError after close(), for
  /// an unknown schema, or beyond 65535 channels.
  std::uint16_t add_channel(std::uint16_t schema, std::string_view topic, std::string_view message_encoding,
                            const std::map<std::string, std::string>& metadata);

  /// Appends one message to the open chunk (sequence numbers count per channel from 0). False, and
  /// nothing written, for an unknown channel, a payload over kMaxMcapMessageBytes, after close() or
  /// after an I/O error (see error()). Never throws.
  bool write(std::uint16_t channel, std::uint64_t log_time, std::uint64_t publish_time,
             std::span<const std::byte> data) noexcept;

  /// Writes the last chunk, the data end, the summary and the footer, and closes the file. Throws
  /// McapError on an I/O error (or one that an earlier write() met). Idempotent.
  void close();

  [[nodiscard]] std::uint64_t message_count() const noexcept { return message_count_; }
  /// Bytes written to the file so far (the open chunk not included).
  [[nodiscard]] std::uint64_t bytes_written() const noexcept { return offset_; }
  /// The first I/O error met, empty without one.
  [[nodiscard]] const std::string& error() const noexcept { return error_; }

 private:
  struct Channel {
    std::uint16_t schema;
    std::string topic;
    std::string message_encoding;
    std::map<std::string, std::string> metadata;
    std::uint32_t sequence{0};
    std::uint64_t count{0};
  };
  struct Schema {
    std::string name;
    std::string encoding;
    std::string data;
  };
  struct ChunkIndex {
    std::uint64_t start_time, end_time, offset, length;
    std::map<std::uint16_t, std::uint64_t> message_index_offsets;
    std::uint64_t message_index_length, compressed_size, uncompressed_size;
  };

  void put(const std::string& bytes);
  bool flush_chunk();
  void fail(const std::string& what);
  [[nodiscard]] std::string schema_record(std::uint16_t id) const;
  [[nodiscard]] std::string channel_record(std::uint16_t id) const;

  std::filesystem::path path_;
  McapWriterOptions options_;
  std::FILE* file_{nullptr};
  std::uint64_t offset_{0};
  std::uint32_t data_crc_{0};  ///< CRC-32 of everything written so far, for the data end record
  std::string error_;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;

  // The open chunk: its records, each channel's (log time, offset) pairs, its time span.
  std::string chunk_;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::uint64_t chunk_start_{0};
  std::uint64_t chunk_end_{0};

  std::vector<ChunkIndex> chunks_;
  std::uint64_t message_count_{0};
  std::uint64_t start_time_{0};
  std::uint64_t end_time_{0};
};

}  // namespace formation::record
