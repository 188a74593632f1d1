#include "formation/record/mcap_reader.hpp"

#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <string_view>

#include "mcap_format.hpp"

namespace formation::record {

namespace {

using namespace mcap;

constexpr std::uint64_t kRecordPrefix = 9;  // opcode and content length

struct Schema {
  std::string name;
  std::string encoding;
};

// The file being read: where, and how to say what is wrong at a record.
struct Context {
  const std::filesystem::path& path;
  const McapVisitor& visitor;
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, McapChannel> channels;

  [[noreturn]] void fail(std::uint64_t offset, const std::string& what) const {
    throw McapReadError(mcap_error_text(path, offset, what));
  }
};

// Little-endian fields of one record's content, each checked to lie inside it.
class Fields {
 public:
  Fields(std::string_view content, const Context& context, std::uint64_t offset, std::string_view what)
      : content_(content), context_(context), offset_(offset), what_(what) {}

  template <typename T>
  T get(std::string_view field) {
    need(sizeof(T), field);
    T value{};
    for (std::size_t i = 0; i < sizeof(T); ++i) {
      value = static_cast<T>(value | (static_cast<T>(static_cast<unsigned char>(content_[at_ + i])) << (8 * i)));
    }
    at_ += sizeof(T);
    return value;
  }
  std::string_view bytes(std::uint64_t n, std::string_view field) {
    need(n, field);
    const std::string_view out = content_.substr(at_, static_cast<std::size_t>(n));
    at_ += static_cast<std::size_t>(n);
    return out;
  }
  std::string_view str(std::string_view field) { return bytes(get<std::uint32_t>(field), field); }
  std::map<std::string, std::string> string_map(std::string_view field) {
    Fields entries(str(field), context_, offset_, what_);
    std::map<std::string, std::string> out;
    while (!entries.done()) {
      const std::string_view key = entries.str(field);
      out[std::string(key)] = std::string(entries.str(field));
    }
    return out;
  }
  [[nodiscard]] bool done() const noexcept { return at_ == content_.size(); }
  [[noreturn]] void fail(const std::string& what) const { context_.fail(offset_, std::string(what_) + ": " + what); }

 private:
  void need(std::uint64_t n, std::string_view field) const {
    if (n > content_.size() - at_) {
      fail(std::string(field) + " needs " + std::to_string(n) + " bytes, " + std::to_string(content_.size() - at_) +
           " are left in the record");
    }
  }

  std::string_view content_;
  const Context& context_;
  std::uint64_t offset_;
  std::string_view what_;
  std::size_t at_{0};
};

void schema_record(Context& c, std::string_view content, std::uint64_t offset) {
  Fields f(content, c, offset, "schema");
  const auto id = f.get<std::uint16_t>("id");
  if (id == 0) f.fail("id 0 is reserved for no schema");
  const std::string name(f.str("name"));
  const std::string encoding(f.str("encoding"));
  static_cast<void>(f.str("data"));
  c.schemas.try_emplace(id, Schema{name, encoding});
}

void channel_record(Context& c, std::string_view content, std::uint64_t offset) {
  Fields f(content, c, offset, "channel");
  McapChannel channel;
  channel.id = f.get<std::uint16_t>("id");
  const auto schema = f.get<std::uint16_t>("schema_id");
  channel.topic = f.str("topic");
  channel.message_encoding = f.str("message_encoding");
  channel.metadata = f.string_map("metadata");
  if (schema != 0) {
    const auto found = c.schemas.find(schema);
    if (found == c.schemas.end())
      f.fail(channel.topic + " names schema " + std::to_string(schema) + ", which no schema record before it defines");
    channel.schema_name = found->second.name;
    channel.schema_encoding = found->second.encoding;
  }
  const auto [where, added] = c.channels.try_emplace(channel.id, std::move(channel));
  if (added && c.visitor.channel) c.visitor.channel(where->second);
}

void message_record(Context& c, std::string_view content, std::uint64_t offset) {
  Fields f(content, c, offset, "message");
  McapMessage message;
  message.channel = f.get<std::uint16_t>("channel_id");
  message.sequence = f.get<std::uint32_t>("sequence");
  message.log_time = f.get<std::uint64_t>("log_time");
  message.publish_time = f.get<std::uint64_t>("publish_time");
  const std::string_view data = content.substr(2 + 4 + 8 + 8);
  message.data = {reinterpret_cast<const std::byte*>(data.data()), data.size()};
  message.offset = offset;
  const auto channel = c.channels.find(message.channel);
  if (channel == c.channels.end())
    f.fail("channel " + std::to_string(message.channel) + ", which no channel record before it defines");
  if (c.visitor.message) c.visitor.message(channel->second, message);
}

// A chunk's records: schemas, channels and messages (others are skipped), each inside the chunk.
void chunk_record(Context& c, std::string_view content, std::uint64_t offset) {
  Fields f(content, c, offset, "chunk");
  static_cast<void>(f.get<std::uint64_t>("message_start_time"));
  static_cast<void>(f.get<std::uint64_t>("message_end_time"));
  const auto uncompressed_size = f.get<std::uint64_t>("uncompressed_size");
  const auto uncompressed_crc = f.get<std::uint32_t>("uncompressed_crc");
  const std::string_view compression = f.str("compression");
  const auto records_size = f.get<std::uint64_t>("records length");
  const std::string_view stored = f.bytes(records_size, "records");
  if (uncompressed_size > kMaxMcapRecordBytes) {
    f.fail("uncompressed_size " + std::to_string(uncompressed_size) + " is over the limit of " +
           std::to_string(kMaxMcapRecordBytes) + " bytes");
  }
  std::string inflated;
  std::string_view records;
  if (compression.empty()) {
    if (records_size != uncompressed_size) {
      f.fail("uncompressed records of " + std::to_string(records_size) + " bytes, uncompressed_size says " +
             std::to_string(uncompressed_size));
    }
    records = stored;
  } else if (compression == "zstd") {
    inflated.resize(static_cast<std::size_t>(uncompressed_size));
    const std::size_t size = ZSTD_decompress(inflated.data(), inflated.size(), stored.data(), stored.size());
    if (ZSTD_isError(size) != 0U) f.fail(std::string("zstd: ") + ZSTD_getErrorName(size));
    if (size != uncompressed_size) {
      f.fail("zstd gives " + std::to_string(size) + " bytes, uncompressed_size says " +
             std::to_string(uncompressed_size));
    }
    records = inflated;
  } else {
    f.fail("compression \"" + std::string(compression) + "\" is not read (zstd or none)");
  }
  if (uncompressed_crc != 0) {
    const std::uint32_t crc = crc32_of(0, records.data(), records.size());
    if (crc != uncompressed_crc) {
      f.fail("the records' CRC-32 is " + std::to_string(crc) + ", the chunk says " + std::to_string(uncompressed_crc));
    }
  }
  Fields inner(records, c, offset, "chunk");
  while (!inner.done()) {
    const auto opcode = inner.get<std::uint8_t>("a record's opcode");
    const auto length = inner.get<std::uint64_t>("a record's length");
    const std::string_view record = inner.bytes(length, "a record of opcode " + std::to_string(opcode));
    if (opcode == kSchema) schema_record(c, record, offset);
    if (opcode == kChannel) channel_record(c, record, offset);
    if (opcode == kMessage) message_record(c, record, offset);
  }
}

struct FileCloser {
  void operator()(std::FILE* file) const noexcept { std::fclose(file); }
};

}  // namespace

std::string mcap_error_text(const std::filesystem::path& path, std::uint64_t offset, const std::string& what) {
  return path.string() + ": offset " + std::to_string(offset) + ": " + what;
}

void read_mcap(const std::filesystem::path& path, const McapVisitor& visitor) {
  Context c{path, visitor, {}, {}};
  std::error_code error;
  if (std::filesystem::exists(path, error) && !std::filesystem::is_regular_file(path, error)) {
    throw McapReadError(path.string() + ": cannot be read (not a regular file)");
  }
  const std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (!file) throw McapReadError(path.string() + ": cannot be read (" + std::strerror(errno) + ")");
  const std::uint64_t size = std::filesystem::file_size(path, error);
  if (error) throw McapReadError(path.string() + ": cannot be read (" + error.message() + ")");
  std::uint64_t offset = 0;
  std::string bytes;
  const auto read = [&](std::uint64_t n, std::string_view what) {
    bytes.resize(static_cast<std::size_t>(n));
    if (n > size - offset || std::fread(bytes.data(), 1, bytes.size(), file.get()) != bytes.size()) {
      c.fail(offset, "the file ends inside " + std::string(what) + " (" + std::to_string(size) + " bytes)");
    }
  };

  read(kMagic.size(), "the magic");
  if (bytes != kMagic) c.fail(0, "not an MCAP file (it does not start with MCAP's magic)");
  std::uint32_t data_crc = crc32_of(0, bytes.data(), bytes.size());
  std::uint32_t summary_crc = 0;
  bool after_data_end = false;
  offset += kMagic.size();
  bool first = true;
  while (true) {
    const std::uint64_t at = offset;
    if (size - offset < kRecordPrefix) c.fail(at, "the file ends without a footer (is it complete?)");
    read(kRecordPrefix, "a record's opcode and length");
    const auto opcode = static_cast<std::uint8_t>(bytes[0]);
    std::uint64_t length = 0;
    for (std::size_t i = 0; i < 8; ++i) length |= std::uint64_t{static_cast<unsigned char>(bytes[1 + i])} << (8 * i);
    std::string prefix = bytes;
    offset += kRecordPrefix;
    if (length > size - offset) {
      c.fail(at, "a record of " + std::to_string(length) + " bytes runs past the end of the file (" +
                     std::to_string(size) + " bytes)");
    }
    if (length > kMaxMcapRecordBytes) {
      c.fail(at, "a record of " + std::to_string(length) + " bytes is over the limit of " +
                     std::to_string(kMaxMcapRecordBytes));
    }
    if (first && opcode != kHeader) c.fail(at, "the first record is not a header");
    first = false;
    read(length, "a record");
    offset += length;
    if (opcode == kFooter) {
      Fields f(bytes, c, at, "footer");
      static_cast<void>(f.get<std::uint64_t>("summary_start"));
      static_cast<void>(f.get<std::uint64_t>("summary_offset_start"));
      // The footer's CRC covers the summary and the footer up to the CRC itself.
      summary_crc = crc32_of(crc32_of(summary_crc, prefix.data(), prefix.size()), bytes.data(), 16);
      const auto crc = f.get<std::uint32_t>("summary_crc");
      if (crc != 0 && after_data_end && crc != summary_crc) {
        c.fail(at,
               "the summary's CRC-32 is " + std::to_string(summary_crc) + ", the footer says " + std::to_string(crc));
      }
      read(kMagic.size(), "the closing magic");
      if (bytes != kMagic) c.fail(offset, "the footer is not followed by MCAP's magic");
      if (offset + kMagic.size() != size) c.fail(offset + kMagic.size(), "bytes after the closing magic");
      return;
    }
    if (after_data_end) {
      summary_crc = crc32_of(crc32_of(summary_crc, prefix.data(), prefix.size()), bytes.data(), bytes.size());
      continue;  // the summary repeats what the data section holds
    }
    if (opcode == kDataEnd) {
      Fields f(bytes, c, at, "data end");
      const auto crc = f.get<std::uint32_t>("data_section_crc");
      if (crc != 0 && crc != data_crc) {
        c.fail(at, "the data section's CRC-32 is " + std::to_string(data_crc) + ", the data end says " +
                       std::to_string(crc));
      }
      after_data_end = true;
      continue;
    }
    data_crc = crc32_of(crc32_of(data_crc, prefix.data(), prefix.size()), bytes.data(), bytes.size());
    if (opcode == kSchema) schema_record(c, bytes, at);
    if (opcode == kChannel) channel_record(c, bytes, at);
    if (opcode == kMessage) message_record(c, bytes, at);
    if (opcode == kChunk) chunk_record(c, bytes, at);
  }
}

}  // namespace formation::record
