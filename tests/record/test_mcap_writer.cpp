// The MCAP writer against a minimal reader written here from the specification (https://mcap.dev/spec):
// the magic, every record's opcode and length, the chunk's zstd payload and CRC, the message indexes and
// chunk indexes pointing at what they index, the statistics, the summary offsets, the footer's CRC and
// the data end's CRC. The npm reader (check_mcap.mjs) reads the files of real runs independently.

#include <gtest/gtest.h>
#include <zlib.h>
#include <zstd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "formation/record/mcap_writer.hpp"

namespace {

using formation::record::McapError;
using formation::record::McapWriter;
using formation::record::McapWriterOptions;

const std::string kMagic{"\x89MCAP0\r\n", 8};

std::uint32_t crc(const std::string& bytes, std::size_t from, std::size_t to) {
  return static_cast<std::uint32_t>(
      ::crc32(0, reinterpret_cast<const Bytef*>(bytes.data() + from), static_cast<uInt>(to - from)));
}

/// Little-endian fields from a byte string, with bounds checks that fail the test.
class Cursor {
 public:
  Cursor(const std::string& bytes, std::size_t at, std::size_t end) : bytes_(bytes), at_(at), end_(end) {}
  template <typename T>
  T get() {
    EXPECT_LE(at_ + sizeof(T), end_);
    if (at_ + sizeof(T) > end_) return T{};
    T value{};
    for (std::size_t i = 0; i < sizeof(T); ++i) {
      value = static_cast<T>(value | (static_cast<T>(static_cast<unsigned char>(bytes_[at_ + i])) << (8 * i)));
    }
    at_ += sizeof(T);
    return value;
  }
  std::string bytes(std::size_t n) {
    EXPECT_LE(at_ + n, end_);
    if (at_ + n > end_) return {};
    std::string out = bytes_.substr(at_, n);
    at_ += n;
    return out;
  }
  std::string str() { return bytes(get<std::uint32_t>()); }
  [[nodiscard]] std::size_t at() const { return at_; }
  [[nodiscard]] std::size_t end() const { return end_; }

 private:
  const std::string& bytes_;
  std::size_t at_;
  std::size_t end_;
};

struct Record {
  std::uint8_t opcode;
  std::size_t offset;   ///< of the opcode, in the file
  std::size_t content;  ///< of the content
  std::size_t length;   ///< of the content
};

/// The records between `from` and `to`, each one's length checked to fit.
std::vector<Record> records(const std::string& bytes, std::size_t from, std::size_t to) {
  std::vector<Record> out;
  Cursor cursor(bytes, from, to);
  while (cursor.at() < to) {
    const std::size_t offset = cursor.at();
    const auto opcode = cursor.get<std::uint8_t>();
    const auto length = cursor.get<std::uint64_t>();
    EXPECT_LE(cursor.at() + length, to) << "record at " << offset;
    if (cursor.at() + length > to) break;
    out.push_back({opcode, offset, cursor.at(), static_cast<std::size_t>(length)});
    static_cast<void>(cursor.bytes(static_cast<std::size_t>(length)));
  }
  return out;
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

std::filesystem::path temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("formation_mcap_" + std::to_string(::getpid()) + "_" + name);
}

std::span<const std::byte> bytes_of(const std::string& text) {
  return {reinterpret_cast<const std::byte*>(text.data()), text.size()};
}

/// What the minimal reader finds in a file.
struct Parsed {
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::string>>> messages;  // channel → (log time, data)
  std::map<std::uint16_t, std::string> topics;
  std::size_t chunks{0};
  std::uint64_t statistics_messages{0};
  std::map<std::uint16_t, std::uint64_t> statistics_counts;
};

Parsed parse(const std::string& file) {
  Parsed parsed;
  EXPECT_GE(file.size(), 2 * kMagic.size() + 29);
  EXPECT_EQ(file.substr(0, 8), kMagic);
  EXPECT_EQ(file.substr(file.size() - 8), kMagic);
  // The footer: the last record before the trailing magic, 20 bytes of content.
  const std::size_t footer = file.size() - 8 - 29;
  Cursor f(file, footer, file.size() - 8);
  EXPECT_EQ(f.get<std::uint8_t>(), 0x02);
  EXPECT_EQ(f.get<std::uint64_t>(), 20U);
  const auto summary_start = static_cast<std::size_t>(f.get<std::uint64_t>());
  const auto summary_offset_start = static_cast<std::size_t>(f.get<std::uint64_t>());
  EXPECT_EQ(f.get<std::uint32_t>(), crc(file, summary_start, footer + 25)) << "summary CRC";

  // The data section: header first, data end last with the CRC of everything before it.
  const std::vector<Record> data = records(file, 8, summary_start);
  EXPECT_GE(data.size(), 2U);
  EXPECT_EQ(data.front().opcode, 0x01);
  Cursor header(file, data.front().content, data.front().content + data.front().length);
  EXPECT_EQ(header.str(), "ros2");
  EXPECT_EQ(header.str(), "formation test");
  EXPECT_EQ(data.back().opcode, 0x0F);
  Cursor data_end(file, data.back().content, data.back().content + data.back().length);
  EXPECT_EQ(data_end.get<std::uint32_t>(), crc(file, 0, data.back().offset)) << "data section CRC";

  std::map<std::size_t, std::size_t> chunk_at;  // file offset → index into data
  for (std::size_t i = 0; i < data.size(); ++i) {
    const Record& r = data[i];
    Cursor c(file, r.content, r.content + r.length);
    if (r.opcode == 0x04) {
      const auto id = c.get<std::uint16_t>();
      static_cast<void>(c.get<std::uint16_t>());
      parsed.topics[id] = c.str();
    }
    if (r.opcode != 0x06) continue;
    chunk_at[r.offset] = i;
    ++parsed.chunks;
    const auto start = c.get<std::uint64_t>();
    const auto end = c.get<std::uint64_t>();
    const auto uncompressed_size = c.get<std::uint64_t>();
    const auto uncompressed_crc = c.get<std::uint32_t>();
    EXPECT_EQ(c.str(), "zstd");
    const std::string compressed = c.bytes(static_cast<std::size_t>(c.get<std::uint64_t>()));
    EXPECT_EQ(c.at(), c.end()) << "chunk record length";
    std::string records_bytes(static_cast<std::size_t>(uncompressed_size), '\0');
    EXPECT_EQ(ZSTD_decompress(records_bytes.data(), records_bytes.size(), compressed.data(), compressed.size()),
              uncompressed_size);
    EXPECT_EQ(crc(records_bytes, 0, records_bytes.size()), uncompressed_crc);
    std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> found;
    for (const Record& m : records(records_bytes, 0, records_bytes.size())) {
      EXPECT_EQ(m.opcode, 0x05);
      Cursor mc(records_bytes, m.content, m.content + m.length);
      const auto channel = mc.get<std::uint16_t>();
      const auto sequence = mc.get<std::uint32_t>();
      const auto log_time = mc.get<std::uint64_t>();
      EXPECT_EQ(mc.get<std::uint64_t>(), log_time) << "publish time";
      EXPECT_EQ(sequence, parsed.messages[channel].size());
      EXPECT_GE(log_time, start);
      EXPECT_LE(log_time, end);
      found[channel].emplace_back(log_time, m.offset);
      parsed.messages[channel].emplace_back(log_time, mc.bytes(mc.end() - mc.at()));
    }
    // Its message indexes follow it, one per channel, each entry pointing at its message.
    std::size_t next = i + 1;
    for (const auto& [channel, entries] : found) {
      EXPECT_LT(next, data.size());
      if (next >= data.size()) break;
      EXPECT_EQ(data[next].opcode, 0x07);
      Cursor ic(file, data[next].content, data[next].content + data[next].length);
      EXPECT_EQ(ic.get<std::uint16_t>(), channel);
      EXPECT_EQ(ic.get<std::uint32_t>(), entries.size() * 16);
      for (const auto& [time, offset] : entries) {
        EXPECT_EQ(ic.get<std::uint64_t>(), time);
        EXPECT_EQ(ic.get<std::uint64_t>(), offset);
      }
      ++next;
    }
  }

  // The summary: groups as the summary offsets say, chunk indexes pointing at the chunks.
  std::map<std::uint8_t, std::pair<std::size_t, std::size_t>> groups;
  for (const Record& r : records(file, summary_offset_start, footer)) {
    EXPECT_EQ(r.opcode, 0x0E);
    Cursor c(file, r.content, r.content + r.length);
    const auto opcode = c.get<std::uint8_t>();
    const auto start = static_cast<std::size_t>(c.get<std::uint64_t>());
    groups[opcode] = {start, start + static_cast<std::size_t>(c.get<std::uint64_t>())};
  }
  EXPECT_TRUE(groups.contains(0x03) && groups.contains(0x04) && groups.contains(0x0B))
      << "schemas, channels, statistics";
  EXPECT_EQ(groups.contains(0x08), parsed.chunks > 0) << "chunk indexes";
  for (const auto& [opcode, span] : groups) {
    for (const Record& r : records(file, span.first, span.second)) EXPECT_EQ(r.opcode, opcode);
  }
  for (const Record& r : records(file, groups[0x0B].first, groups[0x0B].second)) {
    Cursor c(file, r.content, r.content + r.length);
    parsed.statistics_messages = c.get<std::uint64_t>();
    EXPECT_EQ(c.get<std::uint16_t>(), 1U) << "schemas";
    EXPECT_EQ(c.get<std::uint32_t>(), parsed.topics.size()) << "channels";
    EXPECT_EQ(c.get<std::uint32_t>(), 0U);
    EXPECT_EQ(c.get<std::uint32_t>(), 0U);
    EXPECT_EQ(c.get<std::uint32_t>(), parsed.chunks);
    static_cast<void>(c.get<std::uint64_t>());
    static_cast<void>(c.get<std::uint64_t>());
    const std::size_t end = c.get<std::uint32_t>() + c.at();
    while (c.at() < end) {
      const auto channel = c.get<std::uint16_t>();
      parsed.statistics_counts[channel] = c.get<std::uint64_t>();
    }
  }
  std::size_t indexed = 0;
  for (const Record& r : records(file, groups[0x08].first, groups[0x08].second)) {
    Cursor c(file, r.content, r.content + r.length);
    static_cast<void>(c.get<std::uint64_t>());
    static_cast<void>(c.get<std::uint64_t>());
    const auto offset = static_cast<std::size_t>(c.get<std::uint64_t>());
    const auto length = c.get<std::uint64_t>();
    EXPECT_TRUE(chunk_at.contains(offset)) << "chunk index at " << offset;
    if (chunk_at.contains(offset)) {
      EXPECT_EQ(length, data[chunk_at[offset]].length + 9);
    }
    const std::size_t end = c.get<std::uint32_t>() + c.at();
    while (c.at() < end) {
      static_cast<void>(c.get<std::uint16_t>());
      const auto index_offset = static_cast<std::size_t>(c.get<std::uint64_t>());
      EXPECT_EQ(static_cast<unsigned char>(file[index_offset]), 0x07);
    }
    static_cast<void>(c.get<std::uint64_t>());
    EXPECT_EQ(c.str(), "zstd");
    ++indexed;
  }
  EXPECT_EQ(indexed, parsed.chunks);
  return parsed;
}

TEST(McapWriter, RecordsParseBackWithTheirIndexesStatisticsAndCrcs) {
  const auto path = temp_path("layout.mcap");
  McapWriterOptions options;
  options.library = "formation test";
  options.chunk_size = 4096;  // several chunks
  {
    McapWriter writer(path, options);
    const std::uint16_t schema = writer.add_schema("std_msgs/msg/String", "ros2msg", "string data\n");
    EXPECT_EQ(schema, 1U);
    const std::uint16_t a = writer.add_channel(schema, "/a", "cdr", {{"offered_qos_profiles", "- history: 1\n"}});
    const std::uint16_t b = writer.add_channel(schema, "/b", "cdr", {});
    for (std::uint64_t i = 0; i < 500; ++i) {
      // Out of time order within a chunk: the index must still be sorted.
      const std::uint64_t t = 1000 * i + (i % 2 == 0 ? 500 : 0);
      ASSERT_TRUE(writer.write(i % 3 == 0 ? b : a, t, t, bytes_of("message " + std::to_string(i))));
    }
    EXPECT_EQ(writer.message_count(), 500U);
    writer.close();
    writer.close();  // idempotent
  }
  const Parsed parsed = parse(read_file(path));
  EXPECT_GT(parsed.chunks, 1U);
  EXPECT_EQ(parsed.topics.at(0), "/a");
  EXPECT_EQ(parsed.topics.at(1), "/b");
  EXPECT_EQ(parsed.statistics_messages, 500U);
  EXPECT_EQ(parsed.statistics_counts.at(0), parsed.messages.at(0).size());
  EXPECT_EQ(parsed.statistics_counts.at(1), 167U);
  EXPECT_EQ(parsed.messages.at(1).at(2).second, "message 6");
  EXPECT_EQ(parsed.messages.at(1).at(2).first, 6500U);
  std::filesystem::remove(path);
}

TEST(McapWriter, AFileWithoutMessagesHasAnEmptyStatisticsAndNoChunk) {
  const auto path = temp_path("empty.mcap");
  McapWriterOptions options;
  options.library = "formation test";
  {
    McapWriter writer(path, options);
    static_cast<void>(writer.add_channel(writer.add_schema("s", "ros2msg", ""), "/only", "cdr", {}));
  }  // closed by the destructor
  const Parsed parsed = parse(read_file(path));
  EXPECT_EQ(parsed.chunks, 0U);
  EXPECT_EQ(parsed.topics.at(0), "/only");
  EXPECT_EQ(parsed.statistics_messages, 0U);
  EXPECT_EQ(parsed.statistics_counts.at(0), 0U);
  std::filesystem::remove(path);
}

TEST(McapWriter, RefusesAnUnwritableFile) {
  try {
    McapWriter writer("/nonexistent-dir/run.mcap", {});
    FAIL() << "no exception";
  } catch (const McapError& error) {
    EXPECT_NE(std::string(error.what()).find("cannot create /nonexistent-dir/run.mcap"), std::string::npos)
        << error.what();
  }
}

TEST(McapWriter, ReportsAFullDevice) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  McapWriterOptions options;
  options.chunk_size = 1024;
  McapWriter writer("/dev/full", options);  // stdio buffers the header: the failure shows at a flush
  const std::uint16_t channel = writer.add_channel(0, "/x", "cdr", {});
  const std::string big(70000, 'x');
  bool refused = false;
  for (int i = 0; i < 10 && !refused; ++i) refused = !writer.write(channel, 0, 0, bytes_of(big));
  try {
    writer.close();
    FAIL() << "no exception";
  } catch (const McapError& error) {
    EXPECT_NE(std::string(error.what()).find("cannot write /dev/full"), std::string::npos) << error.what();
  }
}

TEST(McapWriter, RefusesWhatBreaksItsLimits) {
  const auto path = temp_path("limits.mcap");
  McapWriterOptions options;
  options.chunk_size = 10;
  EXPECT_THROW(McapWriter(path, options), McapError);
  options.chunk_size = 1 << 20;
  options.zstd_level = 0;
  try {
    McapWriter writer(path, options);
    FAIL() << "no exception";
  } catch (const McapError& error) {
    EXPECT_STREQ(error.what(), "mcap zstd_level = 0 must be in [1, 19]");
  }
  options.zstd_level = 3;
  McapWriter writer(path, options);
  EXPECT_THROW(static_cast<void>(writer.add_channel(7, "/x", "cdr", {})), McapError) << "unknown schema";
  const std::uint16_t channel = writer.add_channel(0, "/x", "cdr", {});
  EXPECT_FALSE(writer.write(channel + 1, 0, 0, bytes_of("x"))) << "unknown channel";
  const std::string huge(formation::record::kMaxMcapMessageBytes + 1, 'x');
  EXPECT_FALSE(writer.write(channel, 0, 0, bytes_of(huge))) << "over the message limit";
  EXPECT_TRUE(writer.write(channel, 0, 0, bytes_of("x")));
  writer.close();
  EXPECT_FALSE(writer.write(channel, 0, 0, bytes_of("x"))) << "after close";
  EXPECT_THROW(static_cast<void>(writer.add_schema("s", "ros2msg", "")), McapError);
  std::filesystem::remove(path);
}

}  // namespace
