#pragma once
// `formation launch`: the whole formation on this machine, one process per robot and one for the
// world, over DDS on the loopback interface. It shows their progress, writes the outputs of
// `formation run` (the world records them) and stops every process on completion, on SIGINT or
// SIGTERM, or as soon as any of them dies.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>

namespace formation::dds {

struct LaunchOptions {
  std::string scenario_file;  ///< empty: the built-in default scenario
  std::filesystem::path out_dir{"formation-out"};
  std::optional<std::uint32_t> domain;  ///< default: ROS_DOMAIN_ID, else 0
  double rate{0.0};                     ///< simulated s per wall s; 0: as fast as the nodes answer
  double reply_timeout{0.5};            ///< see NodeOptions::reply_timeout
  std::string executable;               ///< the `formation` binary to start; default: this one
  bool write_report{true};              ///< DIR/report.html, as `formation run`
  bool allow_infeasible{false};         ///< run a plan that `formation run` would refuse
};

/// The Cyclone DDS configuration that ships with the project (config/cyclonedds-loopback.xml): the
/// installed copy, else the source tree's. Empty when neither exists.
[[nodiscard]] std::filesystem::path shipped_dds_config();

/// The domain of ROS_DOMAIN_ID, or 0 when it is not set. Throws ParameterError when it is not a
/// number in [0, 232].
[[nodiscard]] std::uint32_t default_domain();

/// Runs the formation; returns the exit code (0 when every process completed the run).
int launch(const LaunchOptions& options, std::ostream& out);

}  // namespace formation::dds
