#pragma once
// A fresh directory for a DDS test's outputs: removed when the test passes, kept (and named) when it fails.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <string>
#include <system_error>

namespace formation::dds::test {

class Scratch {
 public:
  /// <temp>/<prefix>-<pid>-<name>, emptied.
  explicit Scratch(const std::string& name, const std::string& prefix = "formation-dds")
      : path_(std::filesystem::temp_directory_path() / (prefix + "-" + std::to_string(getpid()) + "-" + name)) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~Scratch() {
    if (::testing::Test::HasFailure()) {
      std::cerr << "outputs kept in " << path_ << "\n";
    } else {
      std::error_code ignored;
      std::filesystem::remove_all(path_, ignored);
    }
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace formation::dds::test
