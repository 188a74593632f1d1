#pragma once
// The `node` and `launch` subcommands of the `formation` command, kept here so that the command's
// own file only adds them and runs them.

#include <CLI/CLI.hpp>

#include <memory>

namespace formation::dds {

class Commands {
 public:
  virtual ~Commands() = default;
  /// True when the command line chose one of these subcommands.
  [[nodiscard]] virtual bool parsed() const = 0;
  /// Runs the chosen subcommand; returns the process's exit code. Reports its own errors.
  virtual int run() = 0;
};

/// Adds `node` and `launch` to `app`; the returned object holds their options.
[[nodiscard]] std::unique_ptr<Commands> add_commands(CLI::App& app);

}  // namespace formation::dds
