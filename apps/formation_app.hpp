#pragma once
// The `formation` command as a library: its command line, built and parsed without running anything (so
// that a fuzzer can parse any command line), and the command it then runs.

#include <iosfwd>
#include <memory>
#include <optional>

namespace CLI {
class App;
}

namespace formation::app {

class CommandLine {
 public:
  /// Every subcommand and option of `formation` (plan, run, scenario; node and launch with the DDS
  /// runtime), bound to this object's values. Builds them only: nothing is read, written or started.
  CommandLine();
  ~CommandLine();
  CommandLine(const CommandLine&) = delete;
  CommandLine& operator=(const CommandLine&) = delete;

  /// The parser, to inspect its options and their results after parse().
  [[nodiscard]] CLI::App& app() noexcept;

  /// Parses a command line (argv[0] is the program). Empty when a command is to run; else the exit
  /// status of the command line, 0 for --help and 1 for a refused one, after CLI11's text on `out`
  /// (help) or `err` (the refusal). Only CLI11 parses: no file is read and no option's value is used.
  [[nodiscard]] std::optional<int> parse(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

  /// Runs the command parse() chose; returns the process's exit status. Once per object.
  int run();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

/// The `formation` command: parse, then run.
int main(int argc, char** argv);

}  // namespace formation::app
