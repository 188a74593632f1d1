// The command line fuzzed: seeded random command lines, made from the parser's own subcommands and
// options (so that a new option is fuzzed without a line here), with values from the edges (NaN,
// infinities, 1e400, hexadecimal, negative zero, huge integers, text, empty), parsed by
// formation::app::CommandLine as `formation` parses them, without running anything. Every command line
// must end in one of three ways:
//   - refused: exit status 1 and a message on the error stream, none of CLI11's own codes, no
//     309-digit bound in the message;
//   - help: exit status 0, only for -h, --help or --help-all;
//   - accepted: one subcommand chosen, and every numeric option given is finite and within the range
//     its help states (the table kNumericRanges; a numeric option missing from it fails the test).
// Anything else (another exception, a crash under the sanitizers) fails with the command line printed.
//
// Environment:
//   FORMATION_OPTIONS_FUZZ_INPUTS  number of command lines (default 20000)
//   FORMATION_OPTIONS_FUZZ_SEED    seed (default 1); command line i depends on (seed, i) only

#include <gtest/gtest.h>

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <typeinfo>
#include <vector>

#include "formation_app.hpp"

namespace formation::app {
namespace {

std::uint64_t env_count(const char* name, std::uint64_t fallback) {
  const char* text = std::getenv(name);
  return text != nullptr && *text != '\0' ? std::strtoull(text, nullptr, 10) : fallback;
}

/// What each numeric option's help promises: [min, max], the minimum excluded when `open_min`.
struct NumericRange {
  double min;
  double max;
  bool open_min{false};
};
const std::map<std::string, NumericRange> kNumericRanges{
    {"--max-samples", {1.0, 1e12}},
    {"--threads", {0.0, 1024.0}},
    {"--rate", {0.0, 1e6}},
    {"--reply-timeout", {0.0, 3600.0, true}},
    {"--start-timeout", {0.0, 3600.0, true}},
    {"--domain", {0.0, 4294967295.0}},
    {"--robots-per-process", {1.0, 256.0}},
};

// Values from the edges of what a number option may be given, and text.
const std::vector<std::string> kValues{"nan",
                                       "NaN",
                                       "-nan",
                                       "inf",
                                       "-inf",
                                       "Infinity",
                                       "1e400",
                                       "-1e400",
                                       "1e308",
                                       "1.7976931348623157e308",
                                       "1e-320",
                                       "0",
                                       "-0",
                                       "0.0",
                                       "1",
                                       "-1",
                                       "0.5",
                                       "2",
                                       "3600",
                                       "3600.0000001",
                                       "1e6",
                                       "1000001",
                                       "1e12",
                                       "1e12.5",
                                       "1e13",
                                       "1024",
                                       "1025",
                                       "4294967295",
                                       "4294967296",
                                       "-2147483649",
                                       "9223372036854775808",
                                       "0x10",
                                       "0x1p3",
                                       "0b11",
                                       "1,5",
                                       "1.5.",
                                       " 1",
                                       "1 ",
                                       "+1",
                                       "--1",
                                       "",
                                       " ",
                                       "abc",
                                       "１",
                                       "\xff",
                                       "loopback",
                                       "host",
                                       "lan",
                                       "world",
                                       "leader",
                                       "follower",
                                       "left",
                                       "a;b",
                                       "run-7",
                                       "formation-out",
                                       "/nonexistent/x.yaml",
                                       "-",
                                       "--",
                                       "-h",
                                       "--help",
                                       std::string(400, '9'),
                                       std::string(70, 'x')};

const std::vector<std::string> kGarbage{"--bogus", "-x", "--out=", "--=1", "---", "--max-samples=", "=", "-vvv", "--"};

/// A random command line for the subcommands and options of `app` (argv[0] first).
std::vector<std::string> random_command_line(CLI::App& app, std::mt19937_64& random) {
  const auto pick = [&random](const auto& items) -> const auto& {
    return items[std::uniform_int_distribution<std::size_t>(0, items.size() - 1)(random)];
  };
  const auto chance = [&random](double p) { return std::uniform_real_distribution<double>(0.0, 1.0)(random) < p; };
  std::vector<std::string> argv{"formation"};
  std::vector<CLI::App*> commands = app.get_subcommands([](CLI::App*) { return true; });
  if (commands.empty() || chance(0.03)) {
    argv.push_back(pick(kValues));
    return argv;
  }
  CLI::App* command = pick(commands);
  argv.push_back(command->get_name());
  if (command->get_name() == "node")
    argv.push_back(chance(0.9) ? pick(std::vector<std::string>{"world", "leader", "follower"}) : pick(kValues));
  std::vector<CLI::Option*> options = command->get_options(
      [](CLI::Option* option) { return !option->get_lnames().empty() || !option->get_snames().empty(); });
  const std::size_t tokens = std::uniform_int_distribution<std::size_t>(0, 6)(random);
  for (std::size_t k = 0; k < tokens; ++k) {
    if (options.empty() || chance(0.08)) {
      argv.push_back(chance(0.5) ? pick(kGarbage) : pick(kValues));
      continue;
    }
    CLI::Option* option = pick(options);
    const std::string name =
        !option->get_lnames().empty() ? "--" + option->get_lnames().front() : "-" + option->get_snames().front();
    if (name == "--help" && !chance(0.05)) continue;  // a help request ends the parse: keep them rare
    const bool takes_value = option->get_type_size() != 0;
    if (!takes_value) {
      argv.push_back(chance(0.9) ? name : name + "=" + pick(kValues));
    } else if (chance(0.3)) {
      argv.push_back(name + "=" + pick(kValues));
    } else {
      argv.push_back(name);
      if (chance(0.95)) argv.push_back(pick(kValues));
    }
  }
  return argv;
}

std::string shown(const std::vector<std::string>& argv) {
  std::string text;
  for (const std::string& arg : argv) text += (text.empty() ? "" : " ") + ("'" + arg + "'");
  return text;
}

/// True when `text` holds a run of at least `length` digits that is not part of the command line (a
/// bound printed in full, such as DBL_MAX's 309 digits; the user's own long number may be echoed).
bool prints_a_long_number(const std::string& text, std::size_t length, const std::vector<std::string>& argv) {
  std::size_t start = 0;
  for (std::size_t i = 0; i <= text.size(); ++i) {
    if (i < text.size() && text[i] >= '0' && text[i] <= '9') continue;
    if (i - start >= length) {
      const std::string digits = text.substr(start, i - start);
      bool echoed = false;
      for (const std::string& arg : argv) echoed = echoed || arg.find(digits) != std::string::npos;
      if (!echoed) return true;
    }
    start = i + 1;
  }
  return false;
}

/// The option's value type as CLI11 names it (FLOAT, INT, UINT, TEXT, ...), without its checks' words.
std::string kind_of(CLI::Option* option) {
  const std::string type = option->get_type_name();
  return type.substr(0, type.find_first_of(": "));
}

/// The value CLI11 hands the program for a numeric option, or why there is none.
std::optional<double> numeric_value(CLI::Option* option, std::string& why) {
  try {
    const std::string type = kind_of(option);
    if (type == "FLOAT") return option->as<double>();
    if (type == "UINT") return static_cast<double>(option->as<std::uint64_t>());
    return static_cast<double>(option->as<std::int64_t>());
  } catch (const CLI::Error& error) {
    why = error.what();
  }
  return std::nullopt;
}

/// Empty when `argv` ends as the header says; else what went wrong. `outcome`: how it ended.
std::string check(const std::vector<std::string>& argv, std::string& outcome) {
  std::vector<const char*> pointers;
  for (const std::string& arg : argv) pointers.push_back(arg.c_str());
  CommandLine command_line;
  std::ostringstream out;
  std::ostringstream err;
  std::optional<int> status;
  try {
    status = command_line.parse(static_cast<int>(pointers.size()), pointers.data(), out, err);
  } catch (const std::exception& error) {
    return std::string("parse threw ") + typeid(error).name() + ": " + error.what();
  } catch (...) {
    return "parse threw something that is not a std::exception";
  }
  bool help = false;
  for (std::size_t i = 1; i < argv.size(); ++i) help = help || argv[i] == "-h" || argv[i].rfind("--help", 0) == 0;
  if (status) {
    outcome = *status == 0 ? "help" : "refused";
    if (*status == 0) return help ? "" : "exit 0 without a help request: " + out.str() + err.str();
    if (*status != 1) return "exit " + std::to_string(*status) + " (CLI11's own code?)";
    if (err.str().empty()) return "refused without a message";
    if (prints_a_long_number(err.str(), 25, argv)) return "a number printed in full in: " + err.str();
    return "";
  }
  outcome = "accepted";
  std::size_t chosen = 0;
  for (CLI::App* command : command_line.app().get_subcommands([](CLI::App*) { return true; })) {
    if (!command->parsed()) continue;
    ++chosen;
    for (CLI::Option* option : command->get_options()) {
      const std::string type = kind_of(option);
      if (option->count() == 0 || (type != "FLOAT" && type != "INT" && type != "UINT")) continue;
      const std::string name = "--" + option->get_lnames().front();
      const auto range = kNumericRanges.find(name);
      if (range == kNumericRanges.end()) return name + ": a numeric option without a range in kNumericRanges";
      std::string why;
      const std::optional<double> value = numeric_value(option, why);
      if (!value) return name + ": accepted " + option->results().back() + ", which does not convert: " + why;
      const NumericRange& r = range->second;
      const bool inside = std::isfinite(*value) && *value <= r.max && (r.open_min ? *value > r.min : *value >= r.min);
      if (!inside) return name + ": accepted " + option->results().back() + " (" + std::to_string(*value) + ")";
      outcome = "accepted, with a number";
    }
  }
  return chosen == 1 ? "" : "accepted with " + std::to_string(chosen) + " subcommands";
}

/// The command lines of the known breaches of "finite and in range", before any random one.
TEST(OptionsFuzz, KnownEdgesAreRefused) {
  const std::vector<std::vector<std::string>> lines{
      {"formation", "run", "--max-samples", "nan"},
      {"formation", "plan", "--max-samples", "1e400"},
      {"formation", "run", "--threads", "1e9"},
      {"formation", "plan", "--threads", "-1"},
      {"formation", "launch", "--reply-timeout", "nan"},
      {"formation", "launch", "--rate", "nan"},
      {"formation", "launch", "--rate", "inf"},
      {"formation", "node", "world", "--start-timeout", "nan"},
      {"formation", "node", "leader", "--reply-timeout", "0"},
      {"formation", "launch", "--domain", "-1"},
      {"formation", "launch", "--domain", "4294967296"},
  };
  CommandLine probe;
  const bool dds = !probe.app().get_subcommands([](CLI::App* c) { return c->get_name() == "launch"; }).empty();
  for (const std::vector<std::string>& argv : lines) {
    if (!dds && (argv[1] == "launch" || argv[1] == "node")) continue;
    std::vector<const char*> pointers;
    for (const std::string& arg : argv) pointers.push_back(arg.c_str());
    CommandLine command_line;
    std::ostringstream out;
    std::ostringstream err;
    const std::optional<int> status = command_line.parse(static_cast<int>(pointers.size()), pointers.data(), out, err);
    EXPECT_EQ(status, std::optional<int>(1)) << shown(argv);
    EXPECT_NE(err.str().find(argv[argv.size() - 2]), std::string::npos) << shown(argv) << ": " << err.str();
    std::string outcome;
    EXPECT_EQ(check(argv, outcome), "") << shown(argv);
  }
}

TEST(OptionsFuzz, EveryCommandLineIsRefusedHelpedOrInRange) {
  const std::uint64_t inputs = env_count("FORMATION_OPTIONS_FUZZ_INPUTS", 20000);
  const std::uint64_t seed = env_count("FORMATION_OPTIONS_FUZZ_SEED", 1);
  CommandLine shape;  // the subcommands and options to draw from; every input is parsed by a new one
  std::map<std::string, std::uint64_t> commands;
  std::map<std::string, std::uint64_t> outcomes;
  std::size_t failures = 0;
  for (std::uint64_t i = 0; i < inputs && failures < 20; ++i) {
    std::mt19937_64 random(seed * 0x9E3779B97F4A7C15ULL + i);
    const std::vector<std::string> argv = random_command_line(shape.app(), random);
    std::string outcome;
    const std::string failure = check(argv, outcome);
    ++outcomes[outcome];
    if (!failure.empty()) {
      ++failures;
      ADD_FAILURE() << "command line " << i << " (FORMATION_OPTIONS_FUZZ_SEED=" << seed << "): " << shown(argv)
                    << "\n  " << failure;
    }
    const bool command =
        argv.size() > 1 && !shape.app().get_subcommands([&](CLI::App* c) { return c->get_name() == argv[1]; }).empty();
    ++commands[command ? argv[1] : "(no command)"];
  }
  std::cout << "options fuzz: " << inputs << " command lines (seed " << seed << ") over";
  for (const auto& [command, count] : commands) std::cout << " " << command << " " << count;
  std::cout << ";";
  for (const auto& [outcome, count] : outcomes) std::cout << " " << outcome << " " << count;
  std::cout << "\n";
  EXPECT_GT(outcomes["accepted, with a number"], inputs / 100) << "too few accepted numbers to fuzz the checks";
}

}  // namespace
}  // namespace formation::app
