// A seeded random mutator of scenario files (docs/design.md, "Data flow through the layers": file ->
// Scenario -> make_plan): no input, however hostile, may crash, hang,
// exhaust memory or be refused without naming a key, and no accepted plan may hold a NaN or an inf.
//
// Every input starts from the default file (io::default_scenario_yaml()) and the key table
// (io::scenario_keys()): a part of the file (every key is optional; mostly some keys of one or two
// sections, as parsing costs about 7 µs a key, 25 µs under ASan), then 1 to 6 mutations of its lines:
// a value replaced by an extreme number (±1e308, 1e-308, 4.9e-324, ±0, -1, huge integers, .nan, ±.inf),
// a plausible number, a quoted number, a string, a list, a map, null, an alias or deep nesting; keys
// deleted, duplicated, misspelled, unknown keys added; a second YAML document; random bytes (control
// characters, tabs, invalid UTF-8, unicode, YAML indicators) inserted; lines and the file truncated,
// moved, re-indented; very long (10^4 characters), ill-formed or odd robot names; lists of up to a few
// thousand waypoints, followers, anchors and faults.
//
// Each input goes to io::parse_scenario(text, "fuzz"). A refusal must be an io::ScenarioError whose
// message starts with "fuzz:" and names a key, or, for malformed YAML and a second document, a line.
// A lone mutation that the loader must refuse (a second document, a quoted
// string for a number, a robot name that is not a ROS 2 name token or longer than 64 characters) fails
// the test when accepted. An accepted scenario is planned with a budget of 2e4 robot-samples
// (make_plan, require_runnable): a planning refusal must be a ParameterError naming a scenario key, an
// accepted plan must hold only finite references. Any other exception (std::bad_alloc,
// std::length_error, a std::runtime_error without a key) fails with the input. An input that runs longer
// than FORMATION_FUZZ_HANG_SECONDS (default 120) aborts the test with the input printed.
//
// The planner costs about 50 times the loader, so by default (the CI run: 10^5 inputs) it sees every
// accepted input that gives a key it reads an extreme number and every 40th other accepted input. The
// inputs are split into 4 shards, 4 tests that CTest runs in parallel.
//
// Environment:
//   FORMATION_FUZZ_INPUTS       number of inputs over all shards (default 100000)
//   FORMATION_FUZZ_SEED         seed (default 1); input i depends on (seed, i) only
//   FORMATION_FUZZ_PLAN_EVERY   plan every Nth accepted input (default 40; 1: all of them)
//   FORMATION_FUZZ_SHOW         print input number N in full and run only it
//   FORMATION_FUZZ_SLOW_MS      print every input slower than this
//   FORMATION_FUZZ_HANG_SECONDS see above
// The long run, 10^7 inputs (about 40 minutes in a Release build on one core; the planner
// on every accepted input about twice that):
//   FORMATION_FUZZ_INPUTS=10000000 build/tests/test_scenario_fuzz
//   FORMATION_FUZZ_INPUTS=10000000 FORMATION_FUZZ_PLAN_EVERY=1 build/tests/test_scenario_fuzz
// One shard of it on each core: --gtest_filter='*/0' ... '*/3'; other seeds: FORMATION_FUZZ_SEED=2.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <functional>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <typeinfo>
#include <vector>

#include "formation/core/validation.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/scenario.hpp"

namespace formation::io {
namespace {

constexpr const char* kSource = "fuzz";
constexpr double kPlanBudget = 2e4;  // robot-samples: keeps a plan below a few ms
// The planner costs ~25 ms an input under ASan, 50 times the loader: in CI it sees every accepted input
// that gives a key it reads an extreme number and every 40th other accepted input;
// FORMATION_FUZZ_PLAN_EVERY=1 plans them all.
constexpr std::uint64_t kDefaultPlanEvery = 40;

std::uint64_t env_number(const char* name, std::uint64_t fallback) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return fallback;
  std::uint64_t value = 0;
  const auto [end, error] = std::from_chars(text, text + std::strlen(text), value);
  if (error != std::errc() || *end != '\0') {
    ADD_FAILURE() << name << "=" << text << " is not a non-negative integer";
    return fallback;
  }
  return value;
}

/// splitmix64: tiny, fast, and one input's stream depends on (seed, index) only.
class Rng {
 public:
  Rng(std::uint64_t seed, std::uint64_t index)
      : state_(seed * 0x9E3779B97F4A7C15ULL ^ (index + 0x632BE59BD9B4E019ULL)) {
    static_cast<void>(next());
  }
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, n).
  std::size_t below(std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(next() % n); }
  /// Uniform in [low, high).
  double uniform(double low, double high) { return low + (high - low) * static_cast<double>(next() >> 11) * 0x1.0p-53; }
  bool chance(double p) { return uniform(0.0, 1.0) < p; }
  template <class T>
  const T& pick(const std::vector<T>& items) {
    return items[below(items.size())];
  }

 private:
  std::uint64_t state_;
};

std::string number(double value) {
  char buffer[40];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

// ---------------------------------------------------------------------------------------------------
// The default file as lines, its top-level sections, and where each key of the table sits in it.

struct KeyLine {
  std::string key;     ///< dotted, as in the key table
  std::string indent;  ///< the line's leading spaces
  std::string name;    ///< the last part of the key
  std::string value;   ///< the default, as the file prints it
  bool numeric{false};
  bool integral{false};
  std::size_t row{0};                ///< its line
  std::vector<std::size_t> parents;  ///< the lines of the mappings that hold it, outermost first
  std::size_t section{0};
};

struct Template {
  std::vector<std::string> lines;
  std::vector<int> section;  ///< per line: its top-level section, -1 for the comments above the first
  std::size_t sections{0};
  std::vector<KeyLine> keys;  ///< one per key of the table, in its order
  std::map<std::string, std::size_t> key_index;
  std::vector<std::vector<std::size_t>> section_keys;  ///< indices into keys
};

Template make_template() {
  Template t;
  std::istringstream in(default_scenario_yaml());
  std::vector<std::pair<std::string, std::size_t>> open;  // name, line
  std::map<std::string, std::pair<std::size_t, std::vector<std::size_t>>> found;
  int section = -1;
  for (std::string line; std::getline(in, line);) {
    const std::size_t row = t.lines.size();
    t.lines.push_back(line);
    const std::size_t first = line.find_first_not_of(' ');
    if (first == 0 && line[0] != '#') section = static_cast<int>(t.sections++);
    t.section.push_back(section);
    if (first == std::string::npos || line[first] == '#') continue;
    const std::size_t colon = line.find(':', first);
    if (colon == std::string::npos) continue;
    open.resize(std::min(open.size(), first / 2));
    const std::string name = line.substr(first, colon - first);
    std::string value = line.substr(std::min(line.size(), colon + 1));
    if (const std::size_t comment = value.find("  #"); comment != std::string::npos) value.resize(comment);
    value.erase(0, value.find_first_not_of(' '));
    if (value.empty()) {
      open.emplace_back(name, row);
      continue;
    }
    std::string key;
    std::vector<std::size_t> parents;
    for (const auto& [part, part_row] : open) {
      key += part + ".";
      parents.push_back(part_row);
    }
    found[key + name] = {row, parents};
  }
  t.section_keys.resize(t.sections);
  for (const KeyDoc& doc : scenario_keys()) {
    const auto at = found.find(doc.key);
    if (at == found.end()) {
      ADD_FAILURE() << "the default file has no line for the key " << doc.key;
      continue;
    }
    KeyLine k;
    k.key = doc.key;
    k.row = at->second.first;
    k.parents = at->second.second;
    k.section = static_cast<std::size_t>(std::max(0, t.section[k.row]));
    const std::string& line = t.lines[k.row];
    k.indent = line.substr(0, line.find_first_not_of(' '));
    k.name = doc.key.substr(doc.key.rfind('.') + 1);
    k.value = doc.default_value;
    double parsed = 0.0;
    const auto [end, error] = std::from_chars(k.value.data(), k.value.data() + k.value.size(), parsed);
    k.numeric = error == std::errc() && end == k.value.data() + k.value.size();
    k.integral = k.numeric && k.value.find_first_of(".eE") == std::string::npos;
    t.key_index[k.key] = t.keys.size();
    t.section_keys[k.section].push_back(t.keys.size());
    t.keys.push_back(k);
  }
  return t;
}

// ---------------------------------------------------------------------------------------------------
// Values.

const std::vector<std::string> kExtremeNumbers{"1e308",
                                               "-1e308",
                                               "1.7976931348623157e308",
                                               "1e-308",
                                               "-1e-308",
                                               "4.9e-324",
                                               "-4.9e-324",
                                               "2.2250738585072014e-308",
                                               "0",
                                               "-0",
                                               "0.0",
                                               "-0.0",
                                               "-1",
                                               "1",
                                               "2",
                                               "-1e-9",
                                               "1e-9",
                                               "1e9",
                                               "-1e9",
                                               "1e15",
                                               "1e300",
                                               "-1e300",
                                               "1e-300",
                                               "9223372036854775807",
                                               "9223372036854775808",
                                               "-9223372036854775809",
                                               "18446744073709551615",
                                               "18446744073709551616",
                                               "2147483647",
                                               "2147483648",
                                               "-2147483648",
                                               "-2147483649",
                                               "123456789012345678901234567890",
                                               "1e309",
                                               "-1e309",
                                               ".nan",
                                               ".NaN",
                                               ".NAN",
                                               "nan",
                                               ".inf",
                                               ".Inf",
                                               "+.inf",
                                               "-.inf",
                                               "-.Inf",
                                               "inf",
                                               "-inf",
                                               "0x7fffffff",
                                               "0o17",
                                               "1_000",
                                               "1e",
                                               "e5",
                                               "--1",
                                               "+1",
                                               "1.",
                                               "0.5e-3",
                                               "1,5",
                                               "3.14.15"};
const std::vector<std::string> kQuotedNumbers{"\"1.0\"",  "'2.5'",  "\"0\"",  "\"-1\"", "\"1e308\"",
                                              "\".nan\"", "\"10\"", "'0.01'", "!!str 3"};
const std::vector<std::string> kStrings{"abc",
                                        "hermite",
                                        "quintic",
                                        "cubic",
                                        "custom",
                                        "auto",
                                        "none",
                                        "\"\"",
                                        "''",
                                        "yes",
                                        "true",
                                        "false",
                                        "on",
                                        "\"with space\"",
                                        "\"comma, and \\\" quote\"",
                                        "left",
                                        "leader",
                                        "world",
                                        "\"\\x01\\t\\u00e9\"",
                                        "é",
                                        "!!binary aGVsbG8=",
                                        "!!float 1",
                                        "!!int 7",
                                        "!custom 3",
                                        "&anchor 5",
                                        "*anchor",
                                        "*undefined"};
const std::vector<std::string> kNulls{"~", "null", "", "Null", "NULL"};
const std::vector<std::string> kLists{
    "[]",   "[1]",           "[1, 2, 3]", "[[0, 0, 3]]",        "[{}]", "[{x: 1}]", "[null]",
    "[[]]", "[1, [2, [3]]]", "[a, b]",    "[.nan, .inf, -.inf]"};
const std::vector<std::string> kMaps{
    "{}",           "{a: 1}",     "{x: 1, y: 2}", "{name: a}", "{x: 1, y: 2, heading_deg: 3}", "{? [1, 2] : 3}",
    "{<<: {a: 1}}", "{{a: 1}: 2}"};

/// A number near the default: scaled by 10^[-2, 2], sometimes negated.
std::string plausible(Rng& rng, const KeyLine& k) {
  double value = 0.0;
  std::from_chars(k.value.data(), k.value.data() + k.value.size(), value);
  if (value == 0.0) value = rng.uniform(-10.0, 10.0);
  value *= std::pow(10.0, rng.uniform(-2.0, 2.0));
  if (rng.chance(0.1)) value = -value;
  if (k.integral) return std::to_string(static_cast<long long>(std::llround(std::clamp(value, -1e9, 1e9))));
  return number(value);
}

std::string deep_nesting(Rng& rng) {
  static const std::vector<std::size_t> kDepths{10, 100, 1000, 1999, 2001, 5000};  // yaml-cpp stops at 2000
  const std::size_t depth = rng.pick(kDepths);
  if (rng.chance(0.5)) return std::string(depth, '[') + std::string(depth, ']');
  std::string out;
  for (std::size_t i = 0; i < depth; ++i) out += "{a: ";
  return out + "1" + std::string(depth, '}');
}

std::string random_value(Rng& rng, const KeyLine& k) {
  switch (rng.below(12)) {
    case 0:
    case 1:
    case 2: return rng.pick(kExtremeNumbers);
    case 3:
    case 4:
    case 5: return k.numeric ? plausible(rng, k) : rng.pick(kStrings);
    case 6: return rng.pick(kQuotedNumbers);
    case 7: return rng.pick(kStrings);
    case 8: return rng.pick(kLists);
    case 9: return rng.pick(kMaps);
    case 10: return rng.pick(kNulls);
    default: return rng.chance(0.1) ? deep_nesting(rng) : rng.pick(kExtremeNumbers);
  }
}

// Robot names: very long, or holding what breaks a CSV row, a DDS topic or a terminal.
std::string long_name(Rng& rng) {
  const std::size_t length = rng.chance(0.1) ? 10000 : 65 + rng.below(300);
  std::string name(length, 'a');
  for (char& c : name) c = static_cast<char>('a' + rng.below(26));
  return name;
}
// Not a ROS 2 name token (a letter, then letters, digits and underscores), or a reserved name: refused.
const std::vector<std::string> kIllegalNames{
    "\"a,b\"", "\"a\\\"b\"", "\"a\\nb\"", "a/b",   "\"a b\"",    "\"\\x01a\"",    "\"\"", "1abc", "_a",
    "é",       "\"a\\tb\"",  "leader",    "world", "'x;rm -rf'", "\"a\\u0000b\"", "a-b",  "a.b"};
// Legal names that look like numbers or keys: accepted.
const std::vector<std::string> kOddNames{"\"left\"", "nan", "\"inf\"", "Infinity", "info", "e5", "NaN_1"};

std::string printable(const std::string& text, std::size_t limit = 200) {
  std::string out;
  for (const unsigned char c : text.substr(0, limit)) {
    if (c == '\n' || (c >= 0x20 && c < 0x7f)) {
      out += static_cast<char>(c);
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
  }
  if (text.size() > limit) out += "\n... (" + std::to_string(text.size()) + " bytes in all)";
  return out;
}

// ---------------------------------------------------------------------------------------------------
// An input: the default file's lines, each kept or left out, mutated, and what was done to them. The
// lines keep their places (a deleted line is left out, an inserted one goes after a line), so that a
// key's line is found again after any earlier mutation.

struct Slot {
  bool present{false};
  bool edited{false};
  std::string text;                ///< when edited; else the template's line
  std::vector<std::string> after;  ///< lines inserted after this one
};

struct Input {
  const Template* t{nullptr};
  std::vector<Slot> slots;
  std::string suffix;             ///< appended after the lines (a second document)
  std::vector<std::string> done;  ///< what was done, in order
  std::size_t mutations{0};
  std::size_t truncate_at{std::string::npos};
  /// A single mutation that the loader must refuse (a second document, a quoted number, a bad name): its description.
  std::string must_refuse;
  /// A key that the planner reads was set to one of kExtremeNumbers: if accepted, the planner always sees it.
  bool extreme{false};

  [[nodiscard]] const std::string& line(std::size_t row) const {
    return slots[row].edited ? slots[row].text : t->lines[row];
  }
  /// The line to change in place (copied from the template the first time).
  std::string& edit(std::size_t row) {
    Slot& slot = slots[row];
    if (!slot.edited) {
      slot.text = t->lines[row];
      slot.edited = true;
    }
    return slot.text;
  }

  [[nodiscard]] std::string text() const {
    std::string out;
    out.reserve(4096);
    for (std::size_t row = 0; row < slots.size(); ++row) {
      if (slots[row].present) (out += line(row)) += '\n';
      for (const std::string& extra : slots[row].after) (out += extra) += '\n';
    }
    out += suffix;
    if (truncate_at < out.size()) out.resize(truncate_at);
    return out;
  }
};

/// What make_plan and require_runnable read: the leader, the robots' limits, the formation, the step and
/// the run's length, the faults' times.
bool reaches_planner(const std::string& key) {
  for (const char* prefix : {"leader.", "robot.", "formation.", "sim.", "faults."}) {
    if (key.rfind(prefix, 0) == 0) return true;
  }
  return false;
}

void enable(Input& input, const KeyLine& k) {
  for (const std::size_t row : k.parents) input.slots[row].present = true;
  input.slots[k.row].present = true;
}

void set_value(Input& input, const KeyLine& k, const std::string& value) {
  enable(input, k);
  input.edit(k.row) = k.indent + k.name + ": " + value;
}

const KeyLine& key_named(const Template& t, const std::string& key) { return t.keys[t.key_index.at(key)]; }

/// A line of the input, mostly one that holds a key.
std::size_t present_row(Rng& rng, const Input& input, const Template& t) {
  for (int attempt = 0; attempt < 50; ++attempt) {
    const std::size_t row = rng.chance(0.8) ? rng.pick(t.keys).row : rng.below(input.slots.size());
    if (input.slots[row].present) return row;
  }
  return 0;  // the file's first comment line, always present
}

/// Lists of every size up to a few thousand items; the long ones rare, as each item costs about as much
/// as a key (a list of 3000 pushes: 0.4 s under ASan).
std::size_t list_length(Rng& rng) {
  static const std::vector<std::size_t> kLong{500, 999, 1000, 1001, 2000, 3000};  // around the limits of 1000
  if (rng.chance(0.002)) return rng.pick(kLong);
  if (rng.chance(0.05)) return 11 + rng.below(90);
  return rng.below(11);
}

// A list of `n` items, in flow style on the key's line.
std::string many(std::size_t n, const std::function<std::string(std::size_t)>& item) {
  std::string out = "[";
  for (std::size_t i = 0; i < n; ++i) out += (i == 0 ? "" : ", ") + item(i);
  return out + "]";
}

void use_custom_shape(Rng& rng, Input& input, const Template& t) {
  if (rng.chance(0.1)) return;  // keep the shape the file has: a conflict the loader must name
  const KeyLine& shape = key_named(t, "formation.shape");
  if (rng.chance(0.5)) {
    set_value(input, shape, "custom");
  } else {
    input.slots[shape.row].present = false;
  }
}

void mutate_list(Rng& rng, Input& input, const Template& t) {
  std::size_t n = list_length(rng);
  switch (rng.below(6)) {
    case 0: {  // waypoints: each leg of a route costs the planner ~20 ms (0.2 s under ASan), so mostly few
      if (n > 3 && rng.chance(0.9)) n = rng.below(4);
      if (rng.chance(0.8)) set_value(input, key_named(t, "leader.path"), rng.chance(0.5) ? "hermite" : "quintic");
      const bool headings = rng.chance(0.5);
      set_value(input, key_named(t, "leader.waypoints"), many(n, [&](std::size_t i) {
                  const double f = static_cast<double>(i + 1) / static_cast<double>(n + 1);
                  return "{x: " + number(100.0 * f + rng.uniform(-2.0, 2.0)) +
                         ", y: " + number(40.0 * f + rng.uniform(-5.0, 5.0)) +
                         (headings ? ", heading_deg: " + number(rng.uniform(-180.0, 180.0)) : "") + "}";
                }));
      input.done.push_back(std::to_string(n) + " waypoints");
      break;
    }
    case 1: {  // followers
      use_custom_shape(rng, input, t);
      const bool chain = rng.chance(0.3);
      set_value(input, key_named(t, "formation.followers"), many(n, [&](std::size_t i) {
                  return "{name: f" + std::to_string(i) + ", x: " + number(-3.0 * static_cast<double>(i + 1)) +
                         ", y: " + number(rng.uniform(-5.0, 5.0)) +
                         (chain && i > 0 ? ", leader: f" + std::to_string(i - 1) : "") + "}";
                }));
      input.done.push_back(std::to_string(n) + " followers");
      break;
    }
    case 2:  // anchors
      set_value(input, key_named(t, "uwb.anchors"), many(n, [&](std::size_t) {
                  return "[" + number(rng.uniform(-50.0, 150.0)) + ", " + number(rng.uniform(-50.0, 100.0)) + ", " +
                         number(rng.uniform(0.0, 5.0)) + "]";
                }));
      input.done.push_back(std::to_string(n) + " anchors");
      break;
    case 3: {  // pushes
      const std::vector<std::string> robots{"leader", "left", "right", "nobody"};
      set_value(input, key_named(t, "faults.pushes"), many(n, [&](std::size_t) {
                  return "{robot: " + rng.pick(robots) + ", time: " + number(rng.uniform(-1.0, 200.0)) +
                         ", dx: " + number(rng.uniform(-2.0, 2.0)) + ", dy: " + number(rng.uniform(-2.0, 2.0)) + "}";
                }));
      input.done.push_back(std::to_string(n) + " pushes");
      break;
    }
    case 4:  // anchor failures
      set_value(input, key_named(t, "faults.anchor_failures"), many(n, [&](std::size_t) {
                  return "{anchor: " + std::to_string(rng.below(6)) + ", time: " + number(rng.uniform(-1.0, 200.0)) +
                         "}";
                }));
      input.done.push_back(std::to_string(n) + " anchor failures");
      break;
    default:  // outlier bursts
      set_value(input, key_named(t, "faults.outliers"), many(n, [&](std::size_t) {
                  const double start = rng.uniform(-1.0, 150.0);
                  return "{start: " + number(start) + ", end: " + number(start + rng.uniform(-1.0, 50.0)) +
                         ", probability: " + number(rng.uniform(-0.1, 1.1)) + "}";
                }));
      input.done.push_back(std::to_string(n) + " outlier bursts");
      break;
  }
}

void mutate_names(Rng& rng, Input& input, const Template& t) {
  use_custom_shape(rng, input, t);
  const std::size_t kind = rng.below(3);  // long, illegal, odd
  const bool is_long = kind == 0;
  const std::string name = kind == 0 ? long_name(rng) : rng.pick(kind == 1 ? kIllegalNames : kOddNames);
  const std::size_t count = 1 + rng.below(3);
  std::string list = "[";
  for (std::size_t i = 0; i < count; ++i) {
    list += (i == 0 ? "" : ", ") + std::string("{name: ") + (i == 0 ? name : "g" + std::to_string(i)) +
            ", x: " + number(-5.0 * static_cast<double>(i + 1)) + ", y: 0}";
  }
  set_value(input, key_named(t, "formation.followers"), list + "]");
  if (rng.chance(0.3))
    set_value(input, key_named(t, "faults.pushes"), "[{robot: " + name + ", time: 5, dx: 1, dy: 0}]");
  input.done.push_back("follower named " + (is_long ? std::to_string(name.size()) + " letters" : name));
  if (kind == 0) input.must_refuse = input.done.back() + " (a name longer than 64 characters)";
  if (kind == 1) input.must_refuse = input.done.back() + " (not a ROS 2 name token, or reserved)";
}

const std::vector<std::string> kInserted{"\t",
                                         " ",
                                         "\r",
                                         "\n",
                                         "\x01",
                                         "\x07",
                                         "\x08",
                                         "\x0b",
                                         "\x0c",
                                         "\x1b",
                                         "\x1f",
                                         "\x7f",
                                         std::string(1, '\0'),
                                         "\x80",
                                         "\xff",
                                         "\xfe",
                                         "\xc3",
                                         "\xe2\x82",
                                         "\xef\xbb\xbf",
                                         "é",
                                         "你",
                                         "🙂",
                                         "\u200b",
                                         "\u00a0",
                                         "\u2028",
                                         "\u0085",
                                         ":",
                                         ": ",
                                         "-",
                                         "- ",
                                         "[",
                                         "]",
                                         "{",
                                         "}",
                                         ",",
                                         "#",
                                         " #",
                                         "&",
                                         "*",
                                         "!",
                                         "|",
                                         ">",
                                         "'",
                                         "\"",
                                         "%",
                                         "@",
                                         "`",
                                         "?",
                                         "\\",
                                         "---",
                                         "...",
                                         "0",
                                         "9",
                                         "e",
                                         ".",
                                         "~"};

std::string hex_bytes(const std::string& bytes) {
  std::string out;
  for (const unsigned char c : bytes) {
    char hex[8];
    std::snprintf(hex, sizeof hex, "\\x%02x", c);
    out += hex;
  }
  return out;
}

void mutate_once(Rng& rng, Input& input, const Template& t) {
  ++input.mutations;
  switch (rng.below(20)) {
    case 0:
    case 1:
    case 2:
    case 3:
    case 4:
    case 5: {  // a key's value replaced
      const KeyLine& k = rng.pick(t.keys);
      const std::string value = random_value(rng, k);
      set_value(input, k, value);
      input.done.push_back(
          k.key + ": " +
          (value.size() > 60 ? value.substr(0, 60) + "... (" + std::to_string(value.size()) + " chars)" : value));
      const bool quoted = value.front() == '"' || value.front() == '\'' || value.rfind("!!str", 0) == 0;
      input.extreme =
          input.extreme || (reaches_planner(k.key) &&
                            std::find(kExtremeNumbers.begin(), kExtremeNumbers.end(), value) != kExtremeNumbers.end());
      if (k.numeric && quoted) input.must_refuse = input.done.back() + " (a quoted string where a number is required)";
      break;
    }
    case 6: {  // a plausible value: accepted scenarios that the planner must handle
      const KeyLine& k = rng.pick(t.keys);
      const std::string value = k.numeric ? plausible(rng, k) : k.value;
      set_value(input, k, value);
      input.done.push_back(k.key + ": " + value);
      break;
    }
    case 7: {  // a key (or any line) deleted
      const std::size_t row = present_row(rng, input, t);
      input.slots[row].present = false;
      input.done.push_back("deleted line \"" + input.line(row).substr(0, 60) + "\"");
      break;
    }
    case 8: {  // a key duplicated
      const std::size_t row = present_row(rng, input, t);
      input.slots[row].after.push_back(input.line(row));
      input.done.push_back("duplicated line \"" + input.line(row).substr(0, 60) + "\"");
      break;
    }
    case 9: {  // a key misspelled
      const std::size_t row = present_row(rng, input, t);
      std::string& line = input.edit(row);
      const std::size_t first = line.find_first_not_of(' ');
      const std::size_t colon = line.find(':', first == std::string::npos ? 0 : first);
      if (first == std::string::npos || colon == std::string::npos || colon == first) break;
      const std::size_t at = first + rng.below(colon - first);
      switch (rng.below(4)) {
        case 0: line[at] = static_cast<char>('a' + rng.below(26)); break;
        case 1: line.erase(at, 1); break;
        case 2: line.insert(at, 1, static_cast<char>('a' + rng.below(26))); break;
        default: line[at] = static_cast<char>(std::toupper(static_cast<unsigned char>(line[at]))); break;
      }
      input.done.push_back("misspelled \"" + line.substr(0, 60) + "\"");
      break;
    }
    case 10: {  // an unknown key, beside a known one
      const KeyLine& k = rng.pick(t.keys);
      enable(input, k);
      static const std::vector<std::string> kUnknown{"bogus", "max_speeed", "x",    "info", "leader",
                                                     "nan",   "<<",         "\"\"", "? [a]"};
      const std::string& name = rng.pick(kUnknown);
      input.slots[k.row].after.push_back(k.indent + name + ": 1");
      input.done.push_back("unknown key " + name + " beside " + k.key);
      break;
    }
    case 11: {  // a second document
      static const std::vector<std::string> kSecond{"---\nleader:\n  max_speed: 2.0\n",
                                                    "---\n",
                                                    "...\n---\nfoo: 1\n",
                                                    "--- {}\n",
                                                    "---\n# nothing\n",
                                                    "---\n" + default_scenario_yaml(),
                                                    "--- !!str x\n",
                                                    "...\n"};
      const std::string& second = rng.pick(kSecond);
      if (rng.chance(0.8)) {
        input.suffix += second;
        input.done.push_back("appended \"" + printable(second.substr(0, 30)) + "\"");
        // Only after a first document: a base of comments alone (a one-line section such as obstacles,
        // its key dropped) makes the appended one the file's only document.
        bool first_document = !input.suffix.empty() && input.suffix != second;
        for (std::size_t row = 0; row < input.slots.size() && !first_document; ++row) {
          const Slot& slot = input.slots[row];
          const std::string line = slot.edited ? slot.text : t.lines[row];
          const std::size_t start = line.find_first_not_of(' ');
          first_document = !slot.after.empty() || (slot.present && start != std::string::npos && line[start] != '#');
        }
        if (second != "...\n" && first_document) {
          input.must_refuse = input.done.back() + " (a second YAML document)";
        }
      } else {
        const std::size_t row = present_row(rng, input, t);
        input.slots[row].after.push_back(rng.chance(0.5) ? "---" : "...");
        input.done.push_back("document marker after \"" + input.line(row).substr(0, 60) + "\"");
      }
      break;
    }
    case 12:
    case 13: {  // random characters inserted
      const std::size_t row = present_row(rng, input, t);
      std::string& line = input.edit(row);
      const std::size_t at = rng.below(line.size() + 1);
      std::string inserted;
      for (std::size_t i = 0, n = 1 + rng.below(4); i < n; ++i) {
        inserted += rng.chance(0.3) ? std::string(1, static_cast<char>(rng.below(256))) : rng.pick(kInserted);
      }
      line.insert(at, inserted);
      input.done.push_back("inserted \"" + hex_bytes(inserted) + "\" at column " + std::to_string(at + 1) + " of \"" +
                           printable(line.substr(0, 60)) + "\"");
      break;
    }
    case 14: {  // a line truncated
      const std::size_t row = present_row(rng, input, t);
      std::string& line = input.edit(row);
      line.resize(rng.below(line.size() + 1));
      input.done.push_back("truncated a line to \"" + line.substr(0, 60) + "\"");
      break;
    }
    case 15: {  // the file truncated, or a line moved or re-indented
      const std::size_t row = present_row(rng, input, t);
      switch (rng.below(3)) {
        case 0:
          input.truncate_at = rng.below(input.text().size() + 1);
          input.done.push_back("file truncated at byte " + std::to_string(input.truncate_at));
          break;
        case 1: {
          const std::size_t to = present_row(rng, input, t);
          input.slots[to].after.push_back(input.line(row));
          input.slots[row].present = false;
          input.done.push_back("moved \"" + input.line(row).substr(0, 60) + "\" after \"" +
                               input.line(to).substr(0, 60) + "\"");
          break;
        }
        default: {
          std::string& line = input.edit(row);
          if (rng.chance(0.5) && !line.empty() && line[0] == ' ') {
            line.erase(0, 1 + rng.below(2));
          } else {
            line.insert(0, rng.chance(0.7) ? std::string(1 + rng.below(3), ' ') : "\t");
          }
          input.done.push_back("re-indented \"" + printable(line.substr(0, 60)) + "\"");
          break;
        }
      }
      break;
    }
    case 16:
    case 17: mutate_list(rng, input, t); break;
    case 18: mutate_names(rng, input, t); break;
    default: {  // a whole section of the default file added, or one removed
      const std::size_t section = rng.below(t.sections);
      const bool add = rng.chance(0.7);
      for (std::size_t row = 0; row < t.lines.size(); ++row) {
        if (t.section[row] == static_cast<int>(section)) input.slots[row].present = add;
      }
      input.done.push_back(std::string(add ? "added" : "removed") + " section " + std::to_string(section));
      break;
    }
  }
}

/// Input `index` of the run with `seed`: a part of the default file (every key is optional), and then
/// 1 to 6 mutations. Most often the part is some of the keys of one or two of its sections, 1 % of the
/// time all of it: parsing costs about 7 µs a key (25 µs under ASan), and a small file keeps the input
/// cheap. Often the step is coarse enough for the planner's budget.
Input make_input(const Template& t, std::uint64_t seed, std::uint64_t index) {
  Rng rng(seed, index);
  Input input;
  input.t = &t;
  input.slots.resize(t.lines.size());
  const bool whole = rng.chance(0.01);
  std::vector<bool> chosen(t.sections, whole);
  if (!whole) {
    chosen[rng.below(t.sections)] = true;
    for (std::size_t s = 0; s < t.sections; ++s) chosen[s] = chosen[s] || rng.chance(0.05);
  }
  const double keep = whole ? 1.0 : rng.uniform(0.2, 1.0);
  for (std::size_t row = 0; row < t.lines.size(); ++row) {
    input.slots[row].present = t.section[row] < 0 || chosen[static_cast<std::size_t>(t.section[row])];
  }
  for (const KeyLine& k : t.keys) input.slots[k.row].present = input.slots[k.row].present && rng.chance(keep);
  std::string base = whole ? "the whole default file" : "sections";
  if (!whole) {
    for (std::size_t s = 0; s < t.sections; ++s) base += chosen[s] ? " " + std::to_string(s) : "";
    base += ", each key kept with p = " + number(std::round(keep * 100.0) / 100.0);
  }
  if (rng.chance(0.6)) {
    // The default plan lasts 192 s: at most 2e4 robot-samples for its 3 robots need a step of 0.035 s.
    const std::string dt = number(rng.uniform(0.05, 0.1));  // planning costs ~30 µs a sample under ASan
    set_value(input, key_named(t, "sim.dt"), dt);
    base += ", sim.dt: " + dt;
    if (rng.chance(0.9)) {
      // A goal 15 to 35 m away, in the cubic's domain: a plan of a few hundred samples, cheap to make.
      const std::string x = number(rng.uniform(15.0, 35.0));
      const std::string y = number(rng.uniform(-10.0, 15.0));
      set_value(input, key_named(t, "leader.goal.x"), x);
      set_value(input, key_named(t, "leader.goal.y"), y);
      base += ", leader.goal: (" + x + ", " + y + ")";
    }
  }
  input.done.push_back("base: " + base);
  std::size_t mutations = 1;
  while (mutations < 6 && rng.chance(0.5)) ++mutations;
  for (std::size_t m = 0; m < mutations; ++m) mutate_once(rng, input, t);
  if (input.mutations != 1) input.must_refuse.clear();  // only a lone mutation is known to be bad
  return input;
}

std::string describe(std::uint64_t seed, std::uint64_t index, const Input& input, const std::string& text) {
  std::string out = "input " + std::to_string(index) + " (FORMATION_FUZZ_SEED=" + std::to_string(seed) +
                    " FORMATION_FUZZ_SHOW=" + std::to_string(index) + "), mutations:\n";
  for (const std::string& step : input.done) out += "  - " + printable(step, 200) + "\n";
  return out + "text:\n" + printable(text, 3000);
}

// ---------------------------------------------------------------------------------------------------
// A watchdog: one input that runs too long is a hang; it is printed before the test aborts.

class Watchdog {
 public:
  explicit Watchdog(double limit_s) : limit_s_(limit_s), thread_([this] { watch(); }) {}
  Watchdog(const Watchdog&) = delete;
  Watchdog& operator=(const Watchdog&) = delete;
  ~Watchdog() {
    {
      const std::lock_guard lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  /// The input now being run: described only if it hangs. `input` and `text` must live until done().
  void start(std::uint64_t seed, std::uint64_t index, const Input& input, const std::string& text) {
    const std::lock_guard lock(mutex_);
    seed_ = seed;
    index_ = index;
    input_ = &input;
    text_ = &text;
    started_ = std::chrono::steady_clock::now();
  }
  void done() {
    const std::lock_guard lock(mutex_);
    input_ = nullptr;
  }

 private:
  void watch() {
    std::unique_lock lock(mutex_);
    while (!stop_) {
      wake_.wait_for(lock, std::chrono::seconds(1));
      if (input_ != nullptr &&
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count() > limit_s_) {
        std::cerr << "HANG: one input ran longer than " << limit_s_ << " s (FORMATION_FUZZ_HANG_SECONDS):\n"
                  << describe(seed_, index_, *input_, *text_) << std::endl;
        std::abort();
      }
    }
  }

  double limit_s_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::uint64_t seed_{0};
  std::uint64_t index_{0};
  const Input* input_{nullptr};
  const std::string* text_{nullptr};
  std::chrono::steady_clock::time_point started_;
  bool stop_{false};
  std::thread thread_;
};

// ---------------------------------------------------------------------------------------------------

/// Adds the time from its construction to the end of the scope to `total`.
class Stopwatch {
 public:
  explicit Stopwatch(double& total) : total_(total), begin_(std::chrono::steady_clock::now()) {}
  Stopwatch(const Stopwatch&) = delete;
  Stopwatch& operator=(const Stopwatch&) = delete;
  ~Stopwatch() { total_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - begin_).count(); }

 private:
  double& total_;
  std::chrono::steady_clock::time_point begin_;
};

struct Counts {
  std::uint64_t inputs{0};
  std::uint64_t accepted{0};
  std::uint64_t refused_by_loader{0};
  std::uint64_t refused_by_planner{0};
  std::uint64_t planned{0};
  std::uint64_t not_planned{0};  ///< accepted, but outside the FORMATION_FUZZ_PLAN_EVERY subset
};

/// The first few failures of one kind in full, then only their number.
class Failures {
 public:
  void add(const std::string& kind, const std::function<std::string()>& message) {
    if (++count_[kind] <= 3) ADD_FAILURE() << kind << ": " << message();
  }
  [[nodiscard]] std::uint64_t total() const {
    std::uint64_t n = 0;
    for (const auto& [kind, count] : count_) n += count;
    return n;
  }
  void print(std::ostream& out) const {
    for (const auto& [kind, count] : count_) out << "  " << count << " x " << kind << "\n";
  }

 private:
  std::map<std::string, std::uint64_t> count_;
};

bool finite(const ReferenceState& s) {
  for (const double value : {s.t, s.x, s.y, s.heading, s.v, s.omega, s.curvature, s.v_left, s.v_right, s.accel}) {
    if (!std::isfinite(value)) return false;
  }
  return true;
}

std::string first_non_finite(const Plan& plan) {
  for (std::size_t k = 0; k < plan.times.size(); ++k) {
    if (!std::isfinite(plan.times[k])) return "plan.times[" + std::to_string(k) + "] = " + number(plan.times[k]);
  }
  // Every robot's reference at every sample, as the plan's outputs evaluate them; the first robot in plan
  // order with a value that is not finite, at its first such sample.
  struct Found {
    std::size_t robot;
    std::size_t k;
    ReferenceState state;
  };
  std::optional<Found> found;
  PlanSampler sampler(plan);
  for (std::size_t k = 0; k < plan.times.size(); ++k) {
    const std::vector<ReferenceState>& states = sampler.at(plan.times[k]);
    for (std::size_t r = 0; r < states.size() && (!found || r < found->robot); ++r) {
      if (!finite(states[r])) found = Found{r, k, states[r]};
    }
  }
  if (!found) return {};
  const ReferenceState& s = found->state;
  return "robot " + plan.robots[found->robot].name.substr(0, 80) + ", sample " + std::to_string(found->k) + ": t " +
         number(s.t) + ", x " + number(s.x) + ", y " + number(s.y) + ", heading " + number(s.heading) + ", v " +
         number(s.v) + ", omega " + number(s.omega) + ", curvature " + number(s.curvature) + ", v_left " +
         number(s.v_left) + ", v_right " + number(s.v_right) + ", accel " + number(s.accel);
}

/// A key of the table ("sim.dt"), or an item of one of its lists ("faults.pushes[2].time").
bool is_scenario_key(const Template& t, const std::string& field) {
  return t.key_index.count(field.substr(0, field.find('['))) > 0;
}

/// The refusal's message names the source and either a key or, for YAML that cannot be read, a line.
std::string check_refusal(const ScenarioError& error) {
  const std::string what = error.what();
  const std::string head =
      std::string(kSource) + ":" + (error.line() > 0 ? std::to_string(error.line()) + ":" : "") + " ";
  if (what.rfind(head, 0) != 0) return "the message does not start with \"" + head + "\"";
  if (!error.key().empty()) {
    if (what.compare(head.size(), error.key().size() + 2, error.key() + ": ") != 0) {
      return "the message does not name its key " + error.key() + " after \"" + head + "\"";
    }
    return {};
  }
  const bool unreadable = what.find("YAML") != std::string::npos || what.find("document") != std::string::npos;
  if (!unreadable) return "names no key and is not a malformed-YAML or second-document refusal";
  if (error.line() <= 0) return "a malformed-YAML or second-document refusal without a line";
  return {};
}

/// The inputs of every shard together, printed at the end when more than one shard ran.
struct Totals {
  Counts counts;
  double elapsed_s{0.0};
  int shards{0};
};
Totals& totals() {
  static Totals all;
  return all;
}

class PrintTotals : public ::testing::Environment {
 public:
  void TearDown() override {
    const Totals& all = totals();
    if (all.shards < 2) return;
    std::cout << "scenario fuzz, all " << all.shards << " shards: " << all.counts.inputs << " inputs in "
              << all.elapsed_s << " s: " << all.counts.accepted << " accepted, " << all.counts.refused_by_loader
              << " refused by the loader, " << all.counts.refused_by_planner << " refused by the planner, "
              << all.counts.planned << " planned, " << all.counts.not_planned << " accepted but not planned"
              << std::endl;
  }
};
[[maybe_unused]] const ::testing::Environment* const kPrintTotals =
    ::testing::AddGlobalTestEnvironment(new PrintTotals);

/// The inputs are split into kShards consecutive ranges, each its own test, so that CTest can run them
/// on several cores; run in one process (the binary alone), they cover the same inputs one after the other.
constexpr std::uint64_t kShards = 4;

class ScenarioFuzz : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(ScenarioFuzz, EveryInputIsRefusedByKeyOrPlannedFinite) {
  const std::uint64_t inputs = env_number("FORMATION_FUZZ_INPUTS", 100000);
  const std::uint64_t seed = env_number("FORMATION_FUZZ_SEED", 1);
  const std::uint64_t plan_every =
      std::max<std::uint64_t>(1, env_number("FORMATION_FUZZ_PLAN_EVERY", kDefaultPlanEvery));
  const std::uint64_t show = env_number("FORMATION_FUZZ_SHOW", UINT64_MAX);
  const std::uint64_t shard = GetParam();
  std::uint64_t first = inputs / kShards * shard + std::min(shard, inputs % kShards);
  std::uint64_t last = first + inputs / kShards + (shard < inputs % kShards ? 1 : 0);
  if (show != UINT64_MAX) {
    if (shard != 0) GTEST_SKIP() << "FORMATION_FUZZ_SHOW runs its one input in shard 0";
    first = show;
    last = show + 1;
  }
  const Template t = make_template();
  ASSERT_EQ(t.keys.size(), scenario_keys().size());
  // The unmutated file: accepted (the mutations start from a good file).
  ASSERT_NO_THROW(static_cast<void>(parse_scenario(default_scenario_yaml(), kSource)));

  Watchdog watchdog(static_cast<double>(env_number("FORMATION_FUZZ_HANG_SECONDS", 120)));
  const double slow_report_s = static_cast<double>(env_number("FORMATION_FUZZ_SLOW_MS", 0)) * 1e-3;
  Counts counts;
  Failures failures;
  double slowest_s = 0.0;
  std::uint64_t slowest = 0;
  double loader_s = 0.0;
  double planner_s = 0.0;
  std::map<std::string, std::uint64_t> planner_fields;
  const auto begin = std::chrono::steady_clock::now();

  for (std::uint64_t i = first; i < last; ++i) {
    const Input input = make_input(t, seed, i);
    const std::string text = input.text();
    const auto description = [&] { return describe(seed, i, input, text); };
    const auto with = [&](const std::string& what) { return [&, what] { return what + "\n" + description(); }; };
    if (show != UINT64_MAX) std::cout << describe(seed, i, input, text) << "\n";
    ++counts.inputs;
    watchdog.start(seed, i, input, text);
    const auto input_begin = std::chrono::steady_clock::now();

    std::optional<Scenario> scenario;
    {
      const Stopwatch loader_watch(loader_s);
      try {
        scenario = parse_scenario(text, kSource);
      } catch (const ScenarioError& error) {
        ++counts.refused_by_loader;
        if (show != UINT64_MAX) std::cout << "refused by the loader: " << error.what() << "\n";
        if (const std::string wrong = check_refusal(error); !wrong.empty()) {
          failures.add("loader refusal " + wrong, with(printable(error.what(), 300)));
        }
      } catch (const std::exception& error) {
        ++counts.refused_by_loader;
        failures.add("loader threw " + std::string(typeid(error).name()) + " instead of a ScenarioError",
                     with(printable(error.what(), 300)));
      } catch (...) {
        ++counts.refused_by_loader;
        failures.add("loader threw a non-std exception", description);
      }
    }

    if (scenario) {
      ++counts.accepted;
      if (!input.must_refuse.empty()) failures.add("silently misread, accepted", with(input.must_refuse));
      if (!input.extreme && (counts.accepted - 1) % plan_every != 0) {
        ++counts.not_planned;
      } else {
        const Stopwatch planner_watch(planner_s);
        try {
          const Plan plan = plan_scenario(*scenario, {}, kPlanBudget);
          require_runnable(*scenario, plan, kPlanBudget);
          ++counts.planned;
          if (show != UINT64_MAX)
            std::cout << "planned: " << plan.times.size() << " samples, " << plan.robots.size() << " robots\n";
          if (const std::string bad = first_non_finite(plan); !bad.empty())
            failures.add("accepted plan not finite", with(bad));
        } catch (const ParameterError& error) {
          ++counts.refused_by_planner;
          ++planner_fields[error.field().substr(0, error.field().find('['))];
          if (show != UINT64_MAX) std::cout << "refused by the planner: " << error.what() << "\n";
          if (!is_scenario_key(t, error.field())) {
            failures.add("planner refusal naming no scenario key", with(printable(error.what(), 300)));
          }
        } catch (const std::exception& error) {
          ++counts.refused_by_planner;
          failures.add("planner threw " + std::string(typeid(error).name()) + " instead of a ParameterError",
                       with(printable(error.what(), 300)));
        } catch (...) {
          ++counts.refused_by_planner;
          failures.add("planner threw a non-std exception", description);
        }
      }
    }

    watchdog.done();
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - input_begin).count();
    if (slow_report_s > 0.0 && took > slow_report_s) {
      const std::string d = description();
      std::cout << "slow, " << took << " s: " << d.substr(0, d.find("text:"));
    }
    if (took > slowest_s) {
      slowest_s = took;
      slowest = i;
    }
  }

  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  Totals& all = totals();
  all.counts.inputs += counts.inputs;
  all.counts.accepted += counts.accepted;
  all.counts.refused_by_loader += counts.refused_by_loader;
  all.counts.refused_by_planner += counts.refused_by_planner;
  all.counts.planned += counts.planned;
  all.counts.not_planned += counts.not_planned;
  all.elapsed_s += elapsed;
  ++all.shards;
  std::cout << "scenario fuzz, seed " << seed << ", shard " << shard << " of " << kShards << " (inputs " << first
            << " to " << last << "): " << counts.inputs << " inputs in " << elapsed << " s: " << counts.accepted
            << " accepted, " << counts.refused_by_loader << " refused by the loader, " << counts.refused_by_planner
            << " refused by the planner, " << counts.planned << " planned (loader " << loader_s << " s, planner "
            << planner_s << " s)";
  if (plan_every > 1)
    std::cout << " (every " << plan_every << "th accepted input; " << counts.not_planned << " not planned)";
  std::cout << "\nplanner refusals by key:";
  for (const auto& [field, n] : planner_fields) std::cout << " " << field << " " << n;
  if (counts.inputs > 0) {
    const Input input = make_input(t, seed, slowest);
    const std::string d = describe(seed, slowest, input, input.text());
    std::cout << "\nslowest input: " << slowest_s << " s, " << d.substr(0, d.find("text:"));
  }
  std::cout << std::flush;
  if (failures.total() > 0) {
    std::cout << "failures:\n";
    failures.print(std::cout);
  }
  EXPECT_EQ(failures.total(), 0U);
  // The mutations must reach every stage, or the fuzzer tests nothing.
  if (show == UINT64_MAX && counts.inputs >= 1000) {
    EXPECT_GT(counts.refused_by_loader, counts.inputs / 10);
    EXPECT_GT(counts.accepted, counts.inputs / 20);
    EXPECT_GE(20 * counts.planned, counts.planned + counts.refused_by_planner);
  }
}

INSTANTIATE_TEST_SUITE_P(Shard, ScenarioFuzz, ::testing::Range<std::uint64_t>(0, kShards));

}  // namespace
}  // namespace formation::io
