#pragma once
// A sample's serialized form as a Cyclone DDS reader receives it (dds_takecdr): what the DDS tests compare
// the project's own serialization and the ROS 2 wire format with.
#include <dds/ddsi/ddsi_serdata.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "formation/dds/entities.hpp"

namespace formation::dds::test {

/// Waits (at most 5 s) for `writer` and `reader` to match, writes `sample` and returns the bytes `reader`
/// takes, header and padding included; a failure, and no bytes, when none arrive within 5 s.
template <typename T>
std::vector<std::uint8_t> received_bytes(Writer<T>& writer, Reader<T>& reader, const T& sample,
                                         const std::string& topic) {
  for (int i = 0; i < 500 && (writer.matched() == 0 || reader.matched() == 0); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(writer.write(sample));
  for (int i = 0; i < 500; ++i) {
    ddsi_serdata* data = nullptr;
    dds_sample_info_t info;
    if (dds_takecdr(reader.get(), &data, 1, &info, DDS_ANY_STATE) == 1) {
      std::vector<std::uint8_t> bytes(ddsi_serdata_size(data));
      ddsi_serdata_to_ser(data, 0, bytes.size(), bytes.data());
      ddsi_serdata_unref(data);
      return bytes;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ADD_FAILURE() << "no sample received on " << topic;
  return {};
}

}  // namespace formation::dds::test
