// Every output holds only finite numbers, so that a NaN never reaches a reader (docs/design.md, "Data flow
// through the layers": Scenario -> make_plan -> simulate -> summarize -> plan.json, plan.csv,
// robots.csv, summary.json): each example in examples/*.yaml, the default scenario and a seeded sample
// of random valid scenarios is planned, run and rendered by io::run_files, and every file is read back
// as a program would read it. A CSV cell of a numeric column must parse whole to a finite double and
// every row must have the header's number of fields; a JSON file must parse, and every number in it
// must be finite and no value null. Text (robot names, statuses, keys such as "info") is never taken
// for a number, so a robot named "nan" is no false alarm.
//
// FORMATION_FINITE_SAMPLES (default 10) and FORMATION_FINITE_SEED (default 1) choose the random sample.

#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <iostream>
#include <numbers>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "formation/io/run_files.hpp"
#include "formation/io/run_output.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/simulator.hpp"

namespace formation {
namespace {

namespace fs = std::filesystem;

const fs::path kExamples = fs::path(FORMATION_SOURCE_DIR) / "examples";

/// Columns that hold text; every other column of every CSV file is numeric.
const std::set<std::string> kTextColumns{"robot", "status"};

// ---------------------------------------------------------------------------------------------------
// Reading the files back.

/// RFC 4180: fields separated by commas; a quoted field may hold commas, doubled quotes and line breaks;
/// records end with LF or CRLF. Calls `record` with each record's fields, in order, without keeping the
/// file (robots.csv of an example is a few hundred MB). Returns what is malformed, or "".
template <class Record>
std::string for_each_csv_record(std::string_view text, Record&& record) {
  std::vector<std::string_view> fields;
  std::deque<std::string> unescaped;  // quoted fields of the current record (stable addresses)
  std::size_t records = 0;
  std::size_t i = 0;
  while (i < text.size()) {
    fields.clear();
    unescaped.clear();
    const std::string where = " in record " + std::to_string(records + 1);
    for (;;) {
      if (i < text.size() && text[i] == '"') {
        std::string value;
        for (++i;;) {
          const std::size_t quote = text.find('"', i);
          if (quote == std::string_view::npos) return "an unterminated quoted field" + where;
          value.append(text.substr(i, quote - i));
          i = quote + 1;
          if (i < text.size() && text[i] == '"') {
            value += '"';
            ++i;
          } else {
            break;
          }
        }
        unescaped.push_back(std::move(value));
        fields.emplace_back(unescaped.back());
      } else {
        std::size_t end = i;
        while (end < text.size() && text[end] != ',' && text[end] != '\n' && text[end] != '\r' && text[end] != '"')
          ++end;
        if (end < text.size() && text[end] == '"') return "a quote inside an unquoted field" + where;
        fields.push_back(text.substr(i, end - i));
        i = end;
      }
      if (i >= text.size()) return "the last record does not end with a line break";
      if (text[i] == ',') {
        ++i;
        continue;
      }
      if (text[i] == '\r') {
        if (i + 1 >= text.size() || text[i + 1] != '\n') return "a CR that does not end a record" + where;
        ++i;
      }
      if (text[i] != '\n') return "text after a quoted field" + where;
      ++i;
      break;
    }
    ++records;
    record(fields);
  }
  return {};
}

/// All records of a small CSV text.
std::vector<std::vector<std::string>> parse_csv(const std::string& text, std::string& error) {
  std::vector<std::vector<std::string>> rows;
  error = for_each_csv_record(
      text, [&rows](const std::vector<std::string_view>& fields) { rows.emplace_back(fields.begin(), fields.end()); });
  return rows;
}

/// The whole cell as a double, as strtod-like readers (pandas, numpy) would take it.
bool parse_number(std::string_view cell, double& value) {
  if (cell.empty()) return false;
  const auto [end, error] = std::from_chars(cell.data(), cell.data() + cell.size(), value);
  // from_chars reads "nan", "inf" and "infinity"; out of range ("1e400") is an error here too.
  return error == std::errc() && end == cell.data() + cell.size();
}

void expect_finite_csv(const std::string& name, const std::string& text, std::size_t expected_rows) {
  std::vector<std::string> header;
  std::vector<bool> numeric;
  std::size_t robot_column = 0;
  std::size_t rows = 0;
  std::size_t reported = 0;
  const std::string error = for_each_csv_record(text, [&](const std::vector<std::string_view>& row) {
    if (rows++ == 0) {
      header.assign(row.begin(), row.end());
      robot_column = header.size();
      for (std::size_t c = 0; c < header.size(); ++c) {
        numeric.push_back(kTextColumns.count(header[c]) == 0);
        if (header[c] == "robot") robot_column = c;
      }
      return;
    }
    if (reported >= 10) return;
    if (row.size() != header.size()) {
      ADD_FAILURE() << name << " row " << rows << ": " << row.size() << " fields, the header has " << header.size();
      ++reported;
      return;
    }
    for (std::size_t c = 0; c < row.size(); ++c) {
      double value = 0.0;
      if (numeric[c] && !(parse_number(row[c], value) && std::isfinite(value))) {
        ADD_FAILURE() << name << " row " << rows << ", column " << header[c] << " of robot "
                      << (robot_column < row.size() ? row[robot_column] : "?") << ": \"" << row[c]
                      << "\" is not a finite number";
        if (++reported == 10) return;
      }
    }
  });
  EXPECT_TRUE(error.empty()) << name << ": " << error;
  ASSERT_GT(rows, 0U) << name << " is empty";
  EXPECT_EQ(rows - 1, expected_rows) << name << ": data rows";
}

/// Every number finite, no null, anywhere in the document; `where` is the JSON pointer of `node`.
void walk_json(const std::string& name, const nlohmann::json& node, const std::string& where, std::size_t& reported) {
  if (reported >= 10) return;
  if (node.is_null()) {
    ADD_FAILURE() << name << ": " << (where.empty() ? "/" : where) << " is null";
    ++reported;
  } else if (node.is_number_float() && !std::isfinite(node.get<double>())) {
    ADD_FAILURE() << name << ": " << where << " is " << node.get<double>();
    ++reported;
  } else if (node.is_object()) {
    for (const auto& [key, value] : node.items()) walk_json(name, value, where + "/" + key, reported);
  } else if (node.is_array()) {
    for (std::size_t i = 0; i < node.size(); ++i) walk_json(name, node[i], where + "/" + std::to_string(i), reported);
  }
}

void expect_finite_json(const std::string& name, const std::string& text) {
  nlohmann::json document;
  try {
    document = nlohmann::json::parse(text);  // NaN and Infinity are not JSON: a bare one fails here
  } catch (const nlohmann::json::exception& error) {
    FAIL() << name << " is not JSON: " << error.what();
  }
  std::size_t reported = 0;
  walk_json(name, document, "", reported);
}

/// Plans, runs and renders `scenario`, and reads every file back.
void expect_finite_outputs(const Scenario& scenario) {
  const Plan plan = plan_scenario(scenario);
  require_runnable(scenario, plan);
  const SimResult result = simulate(scenario, plan);
  const RunSummary summary = summarize(scenario, plan, result);
  io::OutputFiles files;
  try {
    std::ostringstream robots_csv;
    io::write_robots_csv(robots_csv, result);
    files = io::run_files(plan, robots_csv.str(), summary);
  } catch (const std::exception& error) {
    FAIL() << "the outputs refused to be written: " << error.what();
  }
  std::set<std::string> names;
  for (const auto& [name, text] : files) {
    SCOPED_TRACE(name);
    names.insert(name);
    if (name == "plan.csv") {
      expect_finite_csv(name, text, plan.times.size() * plan.robots.size());
    } else if (name == "robots.csv") {
      expect_finite_csv(name, text, result.times.size() * result.robots.size());
    } else if (name.ends_with(".json")) {
      expect_finite_json(name, text);
    } else {
      ADD_FAILURE() << "an output this test does not know how to read: " << name;
    }
  }
  EXPECT_EQ(names, (std::set<std::string>{"plan.json", "plan.csv", "robots.csv", "summary.json"}));
}

// ---------------------------------------------------------------------------------------------------
// The reader itself: a quoted name with commas is one field, and "nan" or "inf" as a number is caught.

TEST(FiniteOutputsReader, ReadsQuotedFieldsAndCatchesNonFiniteNumbers) {
  std::string error;
  const auto rows = parse_csv("t,robot,x\n0,\"a,\"\"b\"\"\",1.5\r\n1,nan,2\n", error);
  ASSERT_TRUE(error.empty()) << error;
  ASSERT_EQ(rows.size(), 3U);
  EXPECT_EQ(rows[1], (std::vector<std::string>{"0", "a,\"b\"", "1.5"}));
  double value = 0.0;
  for (const char* cell : {"nan", "-nan", "inf", "-inf", "infinity", "1e400"}) {
    EXPECT_FALSE(parse_number(cell, value) && std::isfinite(value)) << cell;
  }
  for (const char* cell : {"", "1.5x", " 1", "+1"}) EXPECT_FALSE(parse_number(cell, value)) << cell;
  EXPECT_TRUE(parse_number("-1.25e-3", value));
  EXPECT_EQ(value, -1.25e-3);
  // A robot named nan is text, not a number.
  expect_finite_csv("names.csv", "t,robot,x\n0,nan,1\n0,inf,2\n", 2);
  EXPECT_NONFATAL_FAILURE(expect_finite_csv("bad.csv", "t,robot,x\n0,a,nan\n", 1), "is not a finite number");
  EXPECT_NONFATAL_FAILURE(expect_finite_csv("bad.csv", "t,robot,x\n0,a,b,1\n", 1), "4 fields, the header has 3");
  EXPECT_NONFATAL_FAILURE(expect_finite_json("bad.json", R"({"info": {"a": [1, null]}})"), "/info/a/1 is null");
  expect_finite_json("good.json", R"({"info": "nan", "inf": [1, 2.5, "inf"]})");
}

// ---------------------------------------------------------------------------------------------------
// The examples and the default scenario.

std::vector<fs::path> example_files() {
  std::vector<fs::path> files;
  for (const fs::directory_entry& entry : fs::directory_iterator(kExamples)) {
    if (entry.is_regular_file() && entry.path().extension() == ".yaml") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

class FiniteOutputsOfExample : public ::testing::TestWithParam<fs::path> {};

TEST_P(FiniteOutputsOfExample, EveryNumberIsFinite) {
  const fs::path& file = GetParam();
  SCOPED_TRACE(file.string());
  expect_finite_outputs(io::load_scenario(file));
}

INSTANTIATE_TEST_SUITE_P(Examples, FiniteOutputsOfExample, ::testing::ValuesIn(example_files()),
                         [](const ::testing::TestParamInfo<fs::path>& info) { return info.param.stem().string(); });

TEST(FiniteOutputs, ExamplesFolderIsFound) { EXPECT_GE(example_files().size(), 5U) << kExamples; }

TEST(FiniteOutputs, DefaultScenario) {
  expect_finite_outputs(io::parse_scenario(io::default_scenario_yaml(), "default"));
}

// ---------------------------------------------------------------------------------------------------
// Random valid scenarios: random poses and headings, each path kind where it is valid, a random shape of
// up to 6 followers, random noise and faults, at most 30 s simulated.

std::uint64_t env_number(const char* name, std::uint64_t fallback) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return fallback;
  std::uint64_t value = fallback;
  std::from_chars(text, text + std::strlen(text), value);
  return value;
}

std::string num(double value) {
  std::ostringstream out;
  out.precision(6);
  out << value;
  return out.str();
}

std::string random_scenario(std::mt19937_64& rng, const std::string& shape) {
  const auto uniform = [&rng](double low, double high) {
    return std::uniform_real_distribution<double>(low, high)(rng);
  };
  const auto below = [&rng](int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); };
  const char* paths[] = {"cubic", "hermite", "quintic"};
  const std::string path = paths[below(3)];
  const double x1 = uniform(-20.0, 20.0);
  const double y1 = uniform(-20.0, 20.0);
  double x2 = 0.0;
  double y2 = 0.0;
  double h1 = 0.0;
  double h2 = 0.0;
  if (path == "cubic") {
    // The cubic y(x) needs cos θ1, cos θ2 and x2 − x1 of one non-zero sign (docs/design.md, defect 1).
    const double sign = below(2) == 0 ? 1.0 : -1.0;
    x2 = x1 + sign * uniform(15.0, 35.0);
    y2 = y1 + uniform(-20.0, 20.0);
    const double base = sign > 0 ? 0.0 : 180.0;
    h1 = base + uniform(-60.0, 60.0);
    h2 = base + uniform(-60.0, 60.0);
  } else {
    const double direction = uniform(-std::numbers::pi, std::numbers::pi);
    const double distance = uniform(15.0, 35.0);
    x2 = x1 + distance * std::cos(direction);
    y2 = y1 + distance * std::sin(direction);
    // Headings within 75° of the direction of travel: sharper ones mostly make plans that a follower
    // cannot drive (it would have to reverse), drawn again below.
    h1 = (direction + uniform(-1.3, 1.3)) * 180.0 / std::numbers::pi;
    h2 = (direction + uniform(-1.3, 1.3)) * 180.0 / std::numbers::pi;
  }
  std::ostringstream out;
  out << "leader:\n"
      << "  start: {x: " << num(x1) << ", y: " << num(y1) << ", heading_deg: " << num(h1) << "}\n"
      << "  goal: {x: " << num(x2) << ", y: " << num(y2) << ", heading_deg: " << num(h2) << "}\n"
      << "  path: " << path << "\n"
      << "  max_speed: " << num(uniform(0.5, 1.5)) << "\n"
      << "  max_accel: " << num(uniform(0.2, 0.6)) << "\n"
      << "  time_scaling: " << (below(3) == 0 ? "auto" : "none") << "\n";
  if (path != "cubic" && below(2) == 0) {
    const double f = uniform(0.3, 0.7);
    out << "  waypoints: [{x: " << num(x1 + f * (x2 - x1) + uniform(-8.0, 8.0))
        << ", y: " << num(y1 + f * (y2 - y1) + uniform(-8.0, 8.0)) << "}]\n";
  }
  const int count = 1 + below(6);
  out << "formation:\n  shape: " << shape << "\n";
  std::vector<std::string> names{"leader"};  // of a custom shape
  if (shape == "custom") {
    out << "  followers:\n";
    // Names that a careless reader would take for numbers or keys, now and then.
    const char* odd[] = {"nan", "inf", "Infinity", "info", "e5", "NaN_1"};
    for (int i = 0; i < count; ++i) {
      names.push_back(below(3) == 0 ? std::string(odd[i]) : "f" + std::to_string(i + 1));
      // A tree: each follower behind the leader or behind an earlier follower.
      const int parent = below(i + 1);
      out << "    - {name: " << names.back() << ", x: " << num(-uniform(3.0, 6.0)) << ", y: " << num(uniform(-4.0, 4.0))
          << (parent == 0 ? std::string() : ", leader: " + names[static_cast<std::size_t>(parent)]) << "}\n";
    }
  } else {
    out << "  side: " << num(uniform(4.0, 10.0)) << "\n  spacing: " << num(uniform(3.0, 6.0)) << "\n  count: " << count
        << "\n  columns: " << 2 + below(2) << "\n";
  }
  const double duration = uniform(5.0, 30.0);
  out << "sim:\n  dt: " << (below(2) == 0 ? "0.01" : "0.02") << "\n  duration: " << num(duration)
      << "\n  seed: " << rng() % 1000000 << "\n";
  // Anchors around everything the formation can reach in the run (the leader at most 1.5 m/s, the
  // followers up to 6 robots × 6 m behind or aside).
  const double margin = 50.0;
  const double xl = std::min(x1, x2) - margin;
  const double xh = std::max(x1, x2) + margin;
  const double yl = std::min(y1, y2) - margin;
  const double yh = std::max(y1, y2) + margin;
  out << "uwb:\n  anchors: [[" << num(xl) << ", " << num(yl) << ", 3], [" << num(xh) << ", " << num(yl) << ", 2.5], ["
      << num(xh) << ", " << num(yh) << ", 3], [" << num(xl) << ", " << num(yh) << ", 3.5]]\n"
      << "  range_noise_std: " << num(uniform(0.01, 0.4)) << "\n"
      << "  loss_probability: " << num(uniform(0.0, 0.3)) << "\n"
      << "  outlier_probability: " << num(uniform(0.0, 0.1)) << "\n"
      << "control:\n  odometry_noise: " << num(uniform(0.0, 0.05)) << "\n"
      << "  mode: " << (below(4) == 0 ? "open_loop" : "closed_loop") << "\n"
      << "  wheels: " << (below(4) == 0 ? "feedforward_only" : "pid") << "\n";
  if (below(2) == 0) {
    const std::string robot = below(2) == 0 ? "leader" : (names.size() > 1 ? names[1] : "");
    out << "faults:\n";
    if (!robot.empty()) {
      out << "  pushes: [{robot: " << robot << ", time: " << num(uniform(0.5, duration - 1.0))
          << ", dx: " << num(uniform(-0.5, 0.5)) << ", dy: " << num(uniform(-0.5, 0.5)) << "}]\n";
    }
    out << "  anchor_failures: [{anchor: " << below(4) << ", time: " << num(uniform(0.5, duration - 1.0)) << "}]\n";
    const double start = uniform(0.0, duration - 2.0);
    out << "  outliers: [{start: " << num(start) << ", end: " << num(start + uniform(0.5, 5.0))
        << ", probability: " << num(uniform(0.0, 0.5)) << "}]\n";
  }
  return out.str();
}

TEST(FiniteOutputs, SeededRandomValidScenarios) {
  const std::uint64_t samples = env_number("FORMATION_FINITE_SAMPLES", 10);
  std::mt19937_64 rng(env_number("FORMATION_FINITE_SEED", 1));
  std::size_t run = 0;
  for (std::uint64_t i = 0; i < samples * 10 && run < samples; ++i) {
    // Each shape in turn, so that ten scenarios hold all seven.
    const char* shapes[] = {"custom", "triangle", "line", "column", "wedge", "diamond", "grid"};
    const std::string yaml = random_scenario(rng, shapes[run % 7]);
    SCOPED_TRACE("random scenario " + std::to_string(i) + ":\n" + yaml);
    Scenario scenario;
    try {
      scenario = io::parse_scenario(yaml, "random");
      const Plan plan = plan_scenario(scenario);
      // A plan that breaks a limit or brings two robots too close is not what a user runs: drawn again.
      // A plan that breaks a limit or brings two robots too close is not what a user runs, and a plan
      // slowed by time scaling to more than a minute is too dear for this sample: drawn again.
      if (!plan.is_drivable() || plan.times.back() > 60.0) continue;
    } catch (const std::exception& error) {
      // The generator aims at valid scenarios; a refusal is a generator bug or a loader bug to look at.
      ADD_FAILURE() << "refused: " << error.what();
      continue;
    }
    ++run;
    std::cout << "random scenario " << i << ": " << to_string(scenario.leader.path) << " path, "
              << to_string(scenario.formation.shape) << " of " << formation_followers(scenario.formation).size()
              << " followers, " << *scenario.sim.duration << " s, " << to_string(scenario.control.mode) << ", "
              << to_string(scenario.wheels) << ", "
              << scenario.faults.pushes.size() + scenario.faults.anchor_failures.size() +
                     scenario.faults.outliers.size()
              << " faults\n";
    expect_finite_outputs(scenario);
  }
  EXPECT_EQ(run, samples) << "too few drivable scenarios drawn";
}

}  // namespace
}  // namespace formation
