#pragma once
// Child processes for `formation launch`, the multi-process tests and the benchmark: posix_spawn,
// an optional pipe of the child's stdout and stderr, signals, and waitpid. A ChildProcess that is
// destroyed while its child runs kills the child (SIGKILL) and reaps it, so no caller leaks one.

#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

namespace formation::dds {

/// How a child ended.
struct ExitStatus {
  bool signaled{false};
  int code{0};    ///< exit code when !signaled
  int signal{0};  ///< the signal that ended it when signaled

  [[nodiscard]] bool success() const noexcept { return !signaled && code == 0; }
  /// "exited with 0", "killed by SIGKILL".
  [[nodiscard]] std::string describe() const;
};

/// The path of the running executable (/proc/self/exe).
[[nodiscard]] std::string current_executable();

class ChildProcess {
 public:
  struct Options {
    std::vector<std::string> env;   ///< "NAME=value" set in addition to (or over) the parent's environment
    bool capture_output{false};     ///< stdout and stderr into a pipe read with read_output()
    bool new_process_group{false};  ///< its own process group, so a terminal's Ctrl-C does not reach it
  };

  ChildProcess() = default;
  /// Starts argv[0] (a path) with `argv`. Throws std::runtime_error when it cannot be started.
  ChildProcess(const std::vector<std::string>& argv, const Options& options);
  ~ChildProcess();
  ChildProcess(ChildProcess&& other) noexcept;
  ChildProcess& operator=(ChildProcess&& other) noexcept;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  [[nodiscard]] pid_t pid() const noexcept { return pid_; }
  /// The read end of the output pipe (-1 without capture, or once it reached end of file).
  [[nodiscard]] int output_fd() const noexcept { return output_fd_; }
  /// Reads what is available from the pipe without blocking and returns the complete lines; at end
  /// of file the last partial line too. Empty when nothing is available.
  [[nodiscard]] std::vector<std::string> read_output();

  /// Its exit status once it has ended (reaped); nothing while it runs.
  [[nodiscard]] std::optional<ExitStatus> poll();
  /// Waits up to `seconds` for it to end.
  [[nodiscard]] std::optional<ExitStatus> wait_for(double seconds);
  [[nodiscard]] bool running() { return !poll().has_value(); }
  /// Sends `signal` while it runs.
  void send(int signal) noexcept;
  /// SIGTERM, then SIGKILL after `grace` seconds; waits for it to end.
  ExitStatus stop(double grace);

 private:
  void release() noexcept;

  pid_t pid_{-1};
  int output_fd_{-1};
  std::string partial_;
  std::optional<ExitStatus> status_;
};

}  // namespace formation::dds
