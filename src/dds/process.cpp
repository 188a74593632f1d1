#include "formation/dds/process.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <map>
#include <stdexcept>
#include <thread>
#include <utility>

extern char** environ;

namespace formation::dds {

namespace {

ExitStatus decode(int status) {
  ExitStatus result;
  if (WIFSIGNALED(status)) {
    result.signaled = true;
    result.signal = WTERMSIG(status);
  } else if (WIFEXITED(status)) {
    result.code = WEXITSTATUS(status);
  }
  return result;
}

}  // namespace

std::string ExitStatus::describe() const {
  if (!signaled) return "exited with " + std::to_string(code);
  const char* name = sigabbrev_np(signal);
  return std::string("killed by ") + (name != nullptr ? std::string("SIG") + name : "signal " + std::to_string(signal));
}

std::string current_executable() {
  std::string path(4096, '\0');
  const ssize_t length = readlink("/proc/self/exe", path.data(), path.size() - 1);
  if (length <= 0) throw std::runtime_error("cannot read /proc/self/exe: " + std::string(std::strerror(errno)));
  path.resize(static_cast<std::size_t>(length));
  return path;
}

ChildProcess::ChildProcess(const std::vector<std::string>& argv, const Options& options) {
  if (argv.empty()) throw std::invalid_argument("ChildProcess: empty argv");
  // The environment: the parent's, with options.env set over it.
  std::map<std::string, std::string> variables;
  for (char** entry = environ; *entry != nullptr; ++entry) {
    const std::string text(*entry);
    variables[text.substr(0, text.find('='))] = text;
  }
  for (const std::string& text : options.env) variables[text.substr(0, text.find('='))] = text;
  std::vector<std::string> env_text;
  for (auto& [name, text] : variables) env_text.push_back(text);
  std::vector<char*> envp;
  for (std::string& text : env_text) envp.push_back(text.data());
  envp.push_back(nullptr);
  std::vector<std::string> args = argv;
  std::vector<char*> argp;
  for (std::string& arg : args) argp.push_back(arg.data());
  argp.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  // The child starts with default signal dispositions and an empty mask, whatever the parent set.
  sigset_t all;
  sigfillset(&all);
  sigset_t none;
  sigemptyset(&none);
  posix_spawnattr_setsigdefault(&attributes, &all);
  posix_spawnattr_setsigmask(&attributes, &none);
  short flags = POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETSIGMASK;
  if (options.new_process_group) {
    flags |= POSIX_SPAWN_SETPGROUP;
    posix_spawnattr_setpgroup(&attributes, 0);
  }
  posix_spawnattr_setflags(&attributes, flags);
  int pipe_fds[2] = {-1, -1};
  if (options.capture_output) {
    if (pipe2(pipe_fds, O_CLOEXEC) != 0) throw std::runtime_error("pipe: " + std::string(std::strerror(errno)));
    posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDERR_FILENO);
  }
  const int error = posix_spawn(&pid_, args[0].c_str(), &actions, &attributes, argp.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attributes);
  if (options.capture_output) close(pipe_fds[1]);
  if (error != 0) {
    pid_ = -1;
    if (options.capture_output) close(pipe_fds[0]);
    throw std::runtime_error("cannot start " + args[0] + ": " + std::strerror(error));
  }
  if (options.capture_output) {
    output_fd_ = pipe_fds[0];
    fcntl(output_fd_, F_SETFL, fcntl(output_fd_, F_GETFL) | O_NONBLOCK);
  }
}

ChildProcess::~ChildProcess() { release(); }

ChildProcess::ChildProcess(ChildProcess&& other) noexcept
    : pid_(std::exchange(other.pid_, -1)),
      output_fd_(std::exchange(other.output_fd_, -1)),
      partial_(std::move(other.partial_)),
      status_(other.status_) {}

ChildProcess& ChildProcess::operator=(ChildProcess&& other) noexcept {
  if (this != &other) {
    release();
    pid_ = std::exchange(other.pid_, -1);
    output_fd_ = std::exchange(other.output_fd_, -1);
    partial_ = std::move(other.partial_);
    status_ = other.status_;
  }
  return *this;
}

void ChildProcess::release() noexcept {
  if (pid_ > 0 && !status_) {
    kill(pid_, SIGKILL);
    int status = 0;
    while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    status_ = decode(status);
  }
  if (output_fd_ >= 0) close(output_fd_);
  output_fd_ = -1;
  pid_ = -1;
}

std::vector<std::string> ChildProcess::read_output() {
  std::vector<std::string> lines;
  if (output_fd_ < 0) return lines;
  char buffer[4096];
  for (;;) {
    const ssize_t count = read(output_fd_, buffer, sizeof buffer);
    if (count > 0) {
      partial_.append(buffer, static_cast<std::size_t>(count));
      continue;
    }
    if (count == 0) {  // end of file: the child closed its output
      close(output_fd_);
      output_fd_ = -1;
    } else if (errno == EINTR) {
      continue;
    }
    break;
  }
  std::size_t begin = 0;
  for (std::size_t end = partial_.find('\n'); end != std::string::npos; end = partial_.find('\n', begin)) {
    lines.push_back(partial_.substr(begin, end - begin));
    begin = end + 1;
  }
  partial_.erase(0, begin);
  if (output_fd_ < 0 && !partial_.empty()) {
    lines.push_back(partial_);
    partial_.clear();
  }
  return lines;
}

std::optional<ExitStatus> ChildProcess::poll() {
  if (status_ || pid_ <= 0) return status_;
  int status = 0;
  const pid_t result = waitpid(pid_, &status, WNOHANG);
  if (result == pid_) status_ = decode(status);
  return status_;
}

std::optional<ExitStatus> ChildProcess::wait_for(double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!poll()) {
    if (std::chrono::steady_clock::now() >= deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return status_;
}

void ChildProcess::send(int signal) noexcept {
  if (pid_ > 0 && !poll()) kill(pid_, signal);
}

ExitStatus ChildProcess::stop(double grace) {
  send(SIGTERM);
  if (const auto status = wait_for(grace)) return *status;
  send(SIGKILL);
  if (const auto status = wait_for(10.0)) return *status;
  release();
  return status_.value_or(ExitStatus{true, 0, SIGKILL});
}

}  // namespace formation::dds
