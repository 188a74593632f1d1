#pragma once
// The processes of one DDS test case: started with their output captured, ended (SIGTERM, then SIGKILL)
// at the end of the case, and their outputs shown when it fails.
#include <gtest/gtest.h>

#include <chrono>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "formation/dds/process.hpp"

namespace formation::dds::test {

class ProcessGroup {
 public:
  ProcessGroup() = default;
  ~ProcessGroup() {
    stop_all();
    if (::testing::Test::HasFailure()) {
      for (const auto& [name, text] : output_) std::cerr << "----- " << name << " -----\n" << text;
    }
  }
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  /// Starts `argv` as `name` (replacing an ended process of that name) with `env` added to the environment.
  ChildProcess& start(const std::string& name, const std::vector<std::string>& argv,
                      const std::vector<std::string>& env) {
    processes_.erase(name);
    auto [it, inserted] = processes_.emplace(name, ChildProcess(argv, {env, true, true}));
    output_[name] += "$ started pid " + std::to_string(it->second.pid()) + "\n";
    return it->second;
  }
  ChildProcess& operator[](const std::string& name) { return processes_.at(name); }

  /// Ends every process still running, collecting what it wrote.
  void stop_all() {
    for (auto& [name, process] : processes_) {
      pump();
      if (process.running()) static_cast<void>(process.stop(5.0));
    }
    pump();
  }

  /// Collects every process's output so far (their pipes must not fill up).
  void pump() {
    for (auto& [name, process] : processes_) {
      for (const std::string& line : process.read_output()) output_[name] += line + "\n";
    }
  }
  [[nodiscard]] const std::string& output(const std::string& name) { return output_[name]; }

  std::optional<ExitStatus> poll(const std::string& name) { return processes_.at(name).poll(); }

  /// Waits up to `seconds` for `name` to end, collecting output.
  std::optional<ExitStatus> wait(const std::string& name, double seconds) {
    const auto start = std::chrono::steady_clock::now();
    while (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < seconds) {
      pump();
      if (auto status = processes_.at(name).poll()) return status;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return std::nullopt;
  }

 private:
  std::map<std::string, ChildProcess> processes_;
  std::map<std::string, std::string> output_;
};

}  // namespace formation::dds::test
