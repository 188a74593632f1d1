// The MCAP reader against the project's writer: every channel and message back in file order, through
// zstd and uncompressed chunks; and each kind of broken file refused with `file: offset N: what`, the
// offset that of the record at fault.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "formation/record/mcap_reader.hpp"
#include "formation/record/mcap_writer.hpp"

namespace {

using formation::record::McapChannel;
using formation::record::McapMessage;
using formation::record::McapReadError;
using formation::record::McapWriter;
using formation::record::McapWriterOptions;

std::filesystem::path temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("formation_reader_" + std::to_string(getpid()) + "_" + name);
}

std::span<const std::byte> bytes_of(const std::string& text) {
  return {reinterpret_cast<const std::byte*>(text.data()), text.size()};
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void write_file(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

struct Read {
  std::vector<std::string> topics;    ///< in the order the channels came
  std::vector<std::string> schemas;   ///< each channel's schema name
  std::vector<std::string> messages;  ///< "topic@log_time:payload", in file order
};

Read read(const std::filesystem::path& path) {
  Read out;
  formation::record::McapVisitor visitor;
  visitor.channel = [&](const McapChannel& channel) {
    out.topics.push_back(channel.topic);
    out.schemas.push_back(channel.schema_name);
  };
  visitor.message = [&](const McapChannel& channel, const McapMessage& message) {
    out.messages.push_back(channel.topic + "@" + std::to_string(message.log_time) + ":" +
                           std::string(reinterpret_cast<const char*>(message.data.data()), message.data.size()));
  };
  formation::record::read_mcap(path, visitor);
  return out;
}

// A file of two channels and `count` messages in chunks of about 1 KiB.
std::vector<std::string> write_sample(const std::filesystem::path& path, const std::string& compression,
                                      int count = 300) {
  McapWriterOptions options;
  options.chunk_size = 1024;
  options.compression = compression;
  McapWriter writer(path, options);
  const std::uint16_t schema = writer.add_schema("std_msgs/msg/String", "ros2msg", "string data\n");
  const std::uint16_t a = writer.add_channel(schema, "/a", "cdr", {{"k", "v"}});
  const std::uint16_t b = writer.add_channel(0, "/b", "json", {});
  std::vector<std::string> written;
  for (int i = 0; i < count; ++i) {
    const std::string payload = "message " + std::to_string(i);
    const auto t = static_cast<std::uint64_t>(1000 * i);
    EXPECT_TRUE(writer.write(i % 3 == 0 ? b : a, t, t, bytes_of(payload)));
    written.push_back((i % 3 == 0 ? "/b@" : "/a@") + std::to_string(t) + ":" + payload);
  }
  writer.close();
  return written;
}

std::uint64_t u64_at(const std::string& bytes, std::size_t at) {
  std::uint64_t value = 0;
  for (std::size_t i = 0; i < 8; ++i) value |= std::uint64_t{static_cast<unsigned char>(bytes[at + i])} << (8 * i);
  return value;
}

// The offset of the first record with `opcode`, walking the records from the header on.
std::size_t record_at(const std::string& bytes, std::uint8_t opcode) {
  std::size_t at = 8;
  while (at + 9 <= bytes.size() && static_cast<std::uint8_t>(bytes[at]) != opcode) at += 9 + u64_at(bytes, at + 1);
  return at;
}

// read_mcap's refusal of `path`, or "" when it reads it.
std::string refusal(const std::filesystem::path& path) {
  try {
    static_cast<void>(read(path));
  } catch (const McapReadError& error) {
    return error.what();
  }
  return "";
}

TEST(McapReader, ReadsBackEveryChannelAndMessageInFileOrder) {
  for (const std::string compression : {"zstd", ""}) {
    const auto path = temp_path("sample.mcap");
    const std::vector<std::string> written = write_sample(path, compression);
    const Read back = read(path);
    EXPECT_EQ(back.topics, (std::vector<std::string>{"/a", "/b"})) << compression;
    EXPECT_EQ(back.schemas, (std::vector<std::string>{"std_msgs/msg/String", ""})) << compression;
    EXPECT_EQ(back.messages, written) << compression;
    std::filesystem::remove(path);
  }
}

TEST(McapReader, ReadsAFileWithoutMessages) {
  const auto path = temp_path("empty.mcap");
  { McapWriter writer(path, {}); }
  const Read back = read(path);
  EXPECT_TRUE(back.topics.empty());
  EXPECT_TRUE(back.messages.empty());
  std::filesystem::remove(path);
}

TEST(McapReader, RefusesEachKindOfBrokenFile) {
  const auto good = temp_path("good.mcap");
  const auto bad = temp_path("bad.mcap");
  static_cast<void>(write_sample(good, ""));
  const std::string bytes = read_file(good);
  const std::string name = bad.string();
  const std::size_t chunk = record_at(bytes, 0x06);
  ASSERT_LT(chunk, bytes.size());
  const auto expect = [&](const std::string& file, const std::string& message) {
    write_file(bad, file);
    EXPECT_EQ(refusal(bad), message);
  };

  expect("short", name + ": offset 0: the file ends inside the magic (5 bytes)");
  expect(std::string(8, 'x') + bytes.substr(8), name + ": offset 0: not an MCAP file (it does not start with MCAP's magic)");
  expect(bytes.substr(0, chunk), name + ": offset " + std::to_string(chunk) +
                                     ": the file ends without a footer (is it complete?)");

  std::string flipped = bytes;
  flipped[bytes.find("message 1") + 8] ^= 0x01;  // a payload byte inside the first (uncompressed) chunk
  write_file(bad, flipped);
  EXPECT_EQ(refusal(bad).rfind(name + ": offset " + std::to_string(chunk) + ": chunk: the records' CRC-32 is ", 0), 0U)
      << refusal(bad);

  std::string long_record = bytes;
  long_record[chunk + 1 + 6] = '\x10';  // the chunk's length: 2^52 bytes more
  write_file(bad, long_record);
  EXPECT_NE(refusal(bad).find(": offset " + std::to_string(chunk) + ": a record of "), std::string::npos);
  EXPECT_NE(refusal(bad).find(" bytes runs past the end of the file"), std::string::npos) << refusal(bad);

  std::string summary = bytes;
  const std::size_t footer = bytes.size() - 8 - (1 + 8 + 20);
  summary[u64_at(bytes, footer + 9) + 9 + 2] ^= 0x01;  // inside the summary's first record
  write_file(bad, summary);
  EXPECT_NE(refusal(bad).find(": the summary's CRC-32 is "), std::string::npos) << refusal(bad);

  std::string schema = bytes;
  schema[bytes.find("string data")] ^= 0x01;  // the schema's text, outside any chunk
  write_file(bad, schema);
  EXPECT_NE(refusal(bad).find(": offset " + std::to_string(record_at(bytes, 0x0F)) + ": the data section's CRC-32 is "),
            std::string::npos)
      << refusal(bad);

  expect(bytes + "x", name + ": offset " + std::to_string(bytes.size()) + ": bytes after the closing magic");

  // A chunk compressed with what the reader does not read: the compression's name in the first chunk.
  static_cast<void>(write_sample(good, "zstd"));
  std::string zstd = read_file(good);
  zstd.replace(zstd.find("zstd"), 4, "lz4x");
  const std::size_t zstd_chunk = record_at(zstd, 0x06);
  expect(zstd, name + ": offset " + std::to_string(zstd_chunk) +
                   ": chunk: compression \"lz4x\" is not read (zstd or none)");

  EXPECT_EQ(refusal(temp_path("missing.mcap")).rfind(temp_path("missing.mcap").string() + ": cannot be read (", 0), 0U);
  EXPECT_EQ(refusal(std::filesystem::temp_directory_path()),
            std::filesystem::temp_directory_path().string() + ": cannot be read (not a regular file)");
  std::filesystem::remove(good);
  std::filesystem::remove(bad);
}

}  // namespace
