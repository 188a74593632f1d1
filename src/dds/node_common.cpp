#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>

#include "formation/dds/nodes.hpp"

namespace formation::dds {

namespace {

volatile std::sig_atomic_t g_stop = 0;

extern "C" void on_stop_signal(int /*signal*/) { g_stop = 1; }

}  // namespace

std::string to_string(Role role) { return enum_name<Role>(kRoleNames, role); }

std::optional<Role> parse_role(std::string_view text) { return enum_value<Role>(kRoleNames, text); }

void install_stop_handlers() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGHUP, &action, nullptr);  // a closed terminal stops a launch as Ctrl-C does
}

bool stop_requested() noexcept { return g_stop != 0; }

void request_stop() noexcept { g_stop = 1; }

void log_line(std::ostream& log, const std::string& text) {
  const auto now = std::chrono::system_clock::now();
  const std::time_t seconds = std::chrono::system_clock::to_time_t(now);
  const auto millis = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm local{};
  localtime_r(&seconds, &local);
  char stamp[32];
  std::snprintf(stamp, sizeof stamp, "%02d:%02d:%02d.%03d", local.tm_hour, local.tm_min, local.tm_sec,
                static_cast<int>(millis));
  log << stamp << " " << text << std::endl;
}

void require_node_faults(const Scenario& scenario) {
  if (!scenario.faults.silences.empty()) {
    throw ParameterError("faults.silences",
                         "a silenced robot is simulated by formation run only: a node that stopped sending would "
                         "hold its neighbours' every step for --reply-timeout");
  }
}

}  // namespace formation::dds
