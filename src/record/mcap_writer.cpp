#include "formation/record/mcap_writer.hpp"

#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <limits>

#include "mcap_format.hpp"

namespace formation::record {

namespace {

using namespace mcap;

// Little-endian fields, as the spec lays them out.
void u8(std::string& out, std::uint8_t value) { out.push_back(static_cast<char>(value)); }
template <typename T>
void le(std::string& out, T value) {
  for (std::size_t i = 0; i < sizeof(T); ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xFFU));
}
void u16(std::string& out, std::uint16_t value) { le(out, value); }
void u32(std::string& out, std::uint32_t value) { le(out, value); }
void u64(std::string& out, std::uint64_t value) { le(out, value); }
void str(std::string& out, std::string_view text) {
  u32(out, static_cast<std::uint32_t>(text.size()));
  out.append(text);
}

// A record: opcode, u64 length of the content, the content.
std::string record(Opcode opcode, const std::string& content) {
  std::string out;
  out.reserve(content.size() + 9);
  u8(out, opcode);
  u64(out, content.size());
  out += content;
  return out;
}

}  // namespace

void McapWriterOptions::validate() const {
  if (chunk_size < 1024 || chunk_size > (std::size_t{64} << 20U)) {
    throw McapError("mcap chunk_size = " + std::to_string(chunk_size) + " must be in [1024, 67108864] bytes");
  }
  if (zstd_level < 1 || zstd_level > 19) {
    throw McapError("mcap zstd_level = " + std::to_string(zstd_level) + " must be in [1, 19]");
  }
  if (!compression.empty() && compression != "zstd") {
    throw McapError("mcap compression = \"" + compression + "\" must be \"zstd\" or \"\" (none)");
  }
}

McapWriter::McapWriter(const std::filesystem::path& path, McapWriterOptions options)
    : path_(path), options_(std::move(options)) {
  options_.validate();
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) throw McapError("cannot create " + path.string() + ": " + std::strerror(errno));
  std::string header;
  str(header, options_.profile);
  str(header, options_.library);
  put(std::string(kMagic) + record(kHeader, header));
  if (!error_.empty()) {
    // The destructor does not run for a constructor that throws: the file is closed here.
    std::fclose(file_);
    file_ = nullptr;
    throw McapError(error_);
  }
}

McapWriter::~McapWriter() {
  try {
    close();
  } catch (...) {
    // Reported by close() to a caller that calls it; a destructor cannot.
  }
}

void McapWriter::put(const std::string& bytes) {
  if (!error_.empty() || file_ == nullptr) return;
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) {
    fail("cannot write " + path_.string() + ": " + std::strerror(errno));
    return;
  }
  data_crc_ = crc32_of(data_crc_, bytes.data(), bytes.size());
  offset_ += bytes.size();
}

void McapWriter::fail(const std::string& what) {
  if (error_.empty()) error_ = what;
}

std::string McapWriter::schema_record(std::uint16_t id) const {
  const Schema& schema = schemas_[id - 1U];
  std::string content;
  u16(content, id);
  str(content, schema.name);
  str(content, schema.encoding);
  str(content, schema.data);
  return record(kSchema, content);
}

std::string McapWriter::channel_record(std::uint16_t id) const {
  const Channel& channel = channels_[id];
  std::string content;
  u16(content, id);
  u16(content, channel.schema);
  str(content, channel.topic);
  str(content, channel.message_encoding);
  std::string map;
  for (const auto& [key, value] : channel.metadata) {
    str(map, key);
    str(map, value);
  }
  str(content, map);
  return record(kChannel, content);
}

std::uint16_t McapWriter::add_schema(std::string_view name, std::string_view encoding, std::string_view data) {
  if (file_ == nullptr) throw McapError("mcap: add_schema after close (" + path_.string() + ")");
  if (schemas_.size() >= std::numeric_limits<std::uint16_t>::max()) {
    throw McapError("mcap: more than 65535 schemas in " + path_.string());
  }
  schemas_.push_back({std::string(name), std::string(encoding), std::string(data)});
  const auto id = static_cast<std::uint16_t>(schemas_.size());
  put(schema_record(id));
  return id;
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema, std::string_view topic, std::string_view message_encoding,
                                      const std::map<std::string, std::string>& metadata) {
  if (file_ == nullptr) throw McapError("mcap: add_channel after close (" + path_.string() + ")");
  if (schema > schemas_.size()) {
    throw McapError("mcap: channel " + std::string(topic) + " names schema " + std::to_string(schema) + " of " +
                    std::to_string(schemas_.size()));
  }
  if (channels_.size() > std::numeric_limits<std::uint16_t>::max()) {
    throw McapError("mcap: more than 65536 channels in " + path_.string());
  }
  channels_.push_back({schema, std::string(topic), std::string(message_encoding), metadata});
  const auto id = static_cast<std::uint16_t>(channels_.size() - 1);
  put(channel_record(id));
  return id;
}

bool McapWriter::write(std::uint16_t channel, std::uint64_t log_time, std::uint64_t publish_time,
                       std::span<const std::byte> data) noexcept {
  if (file_ == nullptr || !error_.empty() || channel >= channels_.size() || data.size() > kMaxMcapMessageBytes) {
    return false;
  }
  try {
    Channel& target = channels_[channel];
    std::string content;
    content.reserve(22 + data.size());
    u16(content, channel);
    u32(content, target.sequence);
    u64(content, log_time);
    u64(content, publish_time);
    content.append(reinterpret_cast<const char*>(data.data()), data.size());
    if (chunk_.empty()) {
      chunk_start_ = log_time;
      chunk_end_ = log_time;
    }
    chunk_index_[channel].emplace_back(log_time, chunk_.size());
    chunk_ += record(kMessage, content);
    chunk_start_ = std::min(chunk_start_, log_time);
    chunk_end_ = std::max(chunk_end_, log_time);
    if (message_count_ == 0) {
      start_time_ = log_time;
      end_time_ = log_time;
    }
    start_time_ = std::min(start_time_, log_time);
    end_time_ = std::max(end_time_, log_time);
    ++message_count_;
    ++target.sequence;
    ++target.count;
    if (chunk_.size() >= options_.chunk_size) return flush_chunk();
    return true;
  } catch (const std::bad_alloc&) {
    fail("out of memory writing " + path_.string());
    return false;
  }
}

bool McapWriter::flush_chunk() {
  if (chunk_.empty()) return error_.empty();
  std::string compressed;
  if (options_.compression.empty()) {
    compressed = chunk_;
  } else {
    compressed.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t size =
        ZSTD_compress(compressed.data(), compressed.size(), chunk_.data(), chunk_.size(), options_.zstd_level);
    if (ZSTD_isError(size) != 0U) {
      fail(std::string("zstd: ") + ZSTD_getErrorName(size) + " (" + path_.string() + ")");
      return false;
    }
    compressed.resize(size);
  }
  std::string content;
  u64(content, chunk_start_);
  u64(content, chunk_end_);
  u64(content, chunk_.size());
  u32(content, crc32_of(0, chunk_.data(), chunk_.size()));
  str(content, options_.compression);
  u64(content, compressed.size());
  content += compressed;

  ChunkIndex index{chunk_start_, chunk_end_, offset_, 0, {}, 0, compressed.size(), chunk_.size()};
  const std::string chunk = record(kChunk, content);
  index.length = chunk.size();
  put(chunk);
  const std::uint64_t indexes_start = offset_;
  for (auto& [channel, entries] : chunk_index_) {
    // Readers binary-search the index by time: sorted by log time, ties in file order.
    std::stable_sort(entries.begin(), entries.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::string body;
    u16(body, channel);
    std::string pairs;
    for (const auto& [time, offset] : entries) {
      u64(pairs, time);
      u64(pairs, offset);
    }
    str(body, pairs);
    index.message_index_offsets[channel] = offset_;
    put(record(kMessageIndex, body));
  }
  index.message_index_length = offset_ - indexes_start;
  chunks_.push_back(std::move(index));
  chunk_.clear();
  chunk_index_.clear();
  return error_.empty();
}

void McapWriter::close() {
  if (file_ == nullptr) {
    if (!error_.empty()) throw McapError(error_);
    return;
  }
  static_cast<void>(flush_chunk());
  std::string data_end;
  u32(data_end, data_crc_);
  put(record(kDataEnd, data_end));

  // The summary: each group's records, then one summary offset per group.
  const std::uint64_t summary_start = offset_;
  std::string summary;
  std::vector<std::tuple<Opcode, std::uint64_t, std::uint64_t>> groups;
  const auto group = [&](Opcode opcode, const std::string& records) {
    if (records.empty()) return;
    groups.emplace_back(opcode, summary_start + summary.size(), records.size());
    summary += records;
  };
  std::string records;
  for (std::size_t id = 1; id <= schemas_.size(); ++id) records += schema_record(static_cast<std::uint16_t>(id));
  group(kSchema, records);
  records.clear();
  for (std::size_t id = 0; id < channels_.size(); ++id) records += channel_record(static_cast<std::uint16_t>(id));
  group(kChannel, records);

  std::string statistics;
  u64(statistics, message_count_);
  u16(statistics, static_cast<std::uint16_t>(schemas_.size()));
  u32(statistics, static_cast<std::uint32_t>(channels_.size()));
  u32(statistics, 0);  // attachments
  u32(statistics, 0);  // metadata
  u32(statistics, static_cast<std::uint32_t>(chunks_.size()));
  u64(statistics, start_time_);
  u64(statistics, end_time_);
  std::string counts;
  for (std::size_t id = 0; id < channels_.size(); ++id) {
    u16(counts, static_cast<std::uint16_t>(id));
    u64(counts, channels_[id].count);
  }
  str(statistics, counts);
  group(kStatistics, record(kStatistics, statistics));

  records.clear();
  for (const ChunkIndex& chunk : chunks_) {
    std::string content;
    u64(content, chunk.start_time);
    u64(content, chunk.end_time);
    u64(content, chunk.offset);
    u64(content, chunk.length);
    std::string offsets;
    for (const auto& [channel, offset] : chunk.message_index_offsets) {
      u16(offsets, channel);
      u64(offsets, offset);
    }
    str(content, offsets);
    u64(content, chunk.message_index_length);
    str(content, options_.compression);
    u64(content, chunk.compressed_size);
    u64(content, chunk.uncompressed_size);
    records += record(kChunkIndex, content);
  }
  group(kChunkIndex, records);

  const std::uint64_t summary_offset_start = summary_start + summary.size();
  for (const auto& [opcode, start, length] : groups) {
    std::string content;
    u8(content, opcode);
    u64(content, start);
    u64(content, length);
    summary += record(kSummaryOffset, content);
  }
  // The footer's CRC covers the summary and the footer up to the CRC itself.
  std::string footer;
  u8(footer, kFooter);
  u64(footer, 8 + 8 + 4);
  u64(footer, summary_start);
  u64(footer, summary_offset_start);
  const std::uint32_t crc = crc32_of(crc32_of(0, summary.data(), summary.size()), footer.data(), footer.size());
  u32(footer, crc);
  put(summary + footer + std::string(kMagic));

  if (std::fclose(file_) != 0) fail("cannot write " + path_.string() + ": " + std::strerror(errno));
  file_ = nullptr;
  if (!error_.empty()) throw McapError(error_);
}

}  // namespace formation::record
