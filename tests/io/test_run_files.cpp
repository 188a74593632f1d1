// The result files and their folder: CSV fields quoted as RFC 4180 says, no non-finite number and no
// null metric in any file, and an output folder that holds one complete set or is left as it was
// (docs/design.md, "Data flow through the layers": plan.json, plan.csv, robots.csv, summary.json).

#include "formation/io/run_files.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "formation/io/plan_output.hpp"
#include "formation/io/run_output.hpp"
#include "formation/sim/scenario.hpp"

namespace formation::io {
namespace {

namespace fs = std::filesystem;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

Plan coarse_plan() {
  Scenario scenario;
  scenario.sim.dt = 0.1;
  return plan_scenario(scenario);
}

/// The message of the OutputError that `action` throws; empty (and a failure) when it throws none.
template <typename Action>
std::string output_error(Action&& action) {
  try {
    action();
  } catch (const OutputError& error) {
    return error.what();
  }
  ADD_FAILURE() << "no OutputError";
  return {};
}

/// A CSV file's records, read as RFC 4180 says (quoted fields may hold commas, quotes and newlines).
std::vector<std::vector<std::string>> parse_csv(const std::string& text) {
  std::vector<std::vector<std::string>> records(1);
  std::string field;
  bool quoted = false;
  bool any = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      records.back().push_back(field);
      field.clear();
    } else if (c == '\n') {
      records.back().push_back(field);
      field.clear();
      records.emplace_back();
    } else {
      field += c;
    }
    any = true;
  }
  if (!records.back().empty() || !field.empty()) {
    records.back().push_back(field);
  } else {
    records.pop_back();
  }
  if (!any) records.clear();
  return records;
}

std::string read(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void write(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
}

std::set<std::string> listing(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.insert(entry.path().filename().string());
  return names;
}

/// A fresh folder under the system's temporary folder, removed at the end.
class Scratch {
 public:
  explicit Scratch(const std::string& name)
      : path_(fs::temp_directory_path() / ("formation-run-files-" + std::to_string(::getpid()) + "-" + name)) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~Scratch() {
    std::error_code error;
    fs::remove_all(path_, error);
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  [[nodiscard]] const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// --- CSV fields -------------------------------------------------------------------------------------

TEST(CsvField, QuotesOnlyWhatNeedsIt) {
  EXPECT_EQ(csv_field("leader"), "leader");
  EXPECT_EQ(csv_field(""), "");
  EXPECT_EQ(csv_field("a,b"), "\"a,b\"");
  EXPECT_EQ(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(csv_field("two\nlines"), "\"two\nlines\"");
  EXPECT_EQ(csv_field("cr\rhere"), "\"cr\rhere\"");
}

// The first `lines` lines of `text`, each with its newline.
std::string first_lines(const std::string& text, std::size_t lines) {
  std::size_t end = 0;
  for (std::size_t i = 0; i < lines; ++i) {
    end = text.find('\n', end);
    if (end == std::string::npos) return text;
    ++end;
  }
  return text.substr(0, end);
}

TEST(PlanCsv, ANameWithACommaAQuoteAndANewlineReadsBackAsOneField) {
  Plan plan = coarse_plan();
  const std::string name = "le,\"ft\"\nrobot";
  plan.robots[1].name = name;
  std::ostringstream out;
  write_plan_csv(out, plan);
  const auto records = parse_csv(out.str());
  ASSERT_EQ(records.size(), 1 + plan.times.size() * plan.robots.size());
  const std::size_t columns = records.front().size();
  EXPECT_EQ(columns, 15U);
  std::size_t named = 0;
  for (const auto& record : records) {
    ASSERT_EQ(record.size(), columns);
    named += record[1] == name ? 1 : 0;
  }
  EXPECT_EQ(named, plan.times.size());
}

TEST(RobotsCsv, ANameWithACommaAQuoteAndANewlineReadsBackAsOneField) {
  const std::string name = "a,\"b\"\nc";
  SimResult result;
  result.times = {0.0, 0.1};
  RobotTrace trace;
  trace.name = name;
  trace.reference.resize(2);
  trace.truth.resize(2);
  trace.v = {0.0, 0.1};
  trace.omega = {0.0, 0.0};
  trace.wheels.resize(2);
  trace.estimate.resize(2);
  trace.command.resize(2);
  trace.status.resize(2);
  trace.safety.resize(2);
  trace.safety_change.resize(2);
  result.robots.push_back(trace);
  std::ostringstream out;
  write_robots_csv(out, result);
  const auto records = parse_csv(out.str());
  ASSERT_EQ(records.size(), 3U);
  EXPECT_EQ(records[0].size(), 20U);
  for (std::size_t i = 1; i < records.size(); ++i) {
    ASSERT_EQ(records[i].size(), 20U) << out.str();
    EXPECT_EQ(records[i][1], name);
  }

  // A value that is not finite is refused with its column, robot and time; the stream holds the header and
  // the rows before it, exactly as a run without the fault writes them.
  result.robots[0].name = "left";
  std::ostringstream clean;
  write_robots_csv(clean, result);
  result.robots[0].truth[1].x = kNaN;
  std::ostringstream refused;
  EXPECT_EQ(output_error([&] { write_robots_csv(refused, result); }), "robots.csv: x of left at t = 0.1 s is nan");
  EXPECT_EQ(refused.str(), first_lines(clean.str(), 2));
}

// --- finite numbers only ----------------------------------------------------------------------------

TEST(PlanFiles, ANonFiniteValueIsRefusedWithItsFileColumnRobotAndTime) {
  const Plan clean = coarse_plan();
  std::ostringstream clean_csv;
  write_plan_csv(clean_csv, clean);
  // A follower's offset that is not a number: its reference is not finite from the first sample on, x first.
  for (const std::size_t robot : {std::size_t{1}, std::size_t{2}}) {
    Plan plan = coarse_plan();
    plan.robots[robot].offset.x() = kNaN;
    std::ostringstream csv;
    EXPECT_EQ(output_error([&] { write_plan_csv(csv, plan); }),
              "plan.csv: x of " + plan.robots[robot].name + " at t = " + csv_number(0.0) + " s is nan");
    // The stream holds the header and the rows written before the refused one (t = 0 of the robots before it),
    // exactly as a plan without the fault writes them.
    EXPECT_EQ(csv.str(), first_lines(clean_csv.str(), 1 + robot)) << "robot " << robot;
    EXPECT_NE(output_error([&] {
                static_cast<void>(plan_files(plan));
              }).find("plan.csv: x of " + plan.robots[robot].name + " at t = 0 s is nan"),
              std::string::npos);
  }
  Plan plan = coarse_plan();
  plan.robots[1].offset.y() = kInf;
  std::ostringstream csv;
  EXPECT_EQ(output_error([&] { write_plan_csv(csv, plan); }),
            "plan.csv: x of left at t = 0 s is -inf");  // heading 30°: x − sin·inf
  EXPECT_EQ(csv.str(), first_lines(clean_csv.str(), 2));
}

TEST(PlanFiles, ANonFiniteJsonValueIsRefusedWithItsKeyAndRobot) {
  Plan plan = coarse_plan();
  plan.robots[2].max_wheel_speed = kNaN;
  EXPECT_EQ(output_error([&] { static_cast<void>(plan_files(plan)); }),
            "plan.json: robots[right].max_wheel_speed_mps is nan");
  nlohmann::json document{{"a", {{"b", {1.0, -kInf}}}}};
  EXPECT_EQ(output_error([&] { require_finite_json(document, "x.json"); }), "x.json: a.b[1] is -inf");
}

TEST(PlanJson, HasNoNullAndLeavesOutTheClosestApproachOfASingleRobot) {
  Plan plan = coarse_plan();
  const std::string pair = plan_to_json(plan).dump();
  EXPECT_EQ(pair.find("null"), std::string::npos);
  EXPECT_TRUE(plan_to_json(plan).contains("closest_approach"));
  plan.robots.resize(1);
  const nlohmann::json single = plan_to_json(plan);
  EXPECT_FALSE(single.contains("closest_approach"));
  EXPECT_EQ(single.dump().find("null"), std::string::npos);
}

TEST(SummaryJson, AnUndefinedMetricIsLeftOutAndItsFlagKept) {
  StepMetrics never_settled;
  never_settled.rise_time_s = 0.4;
  never_settled.rose = true;
  never_settled.overshoot_percent = 3.0;
  never_settled.settling_time_s = kNaN;
  never_settled.steady_state_error = 0.1;
  never_settled.final_value = 0.9;
  const nlohmann::json unsettled = step_metrics_to_json(never_settled);
  EXPECT_FALSE(unsettled.contains("settling_time_s"));
  EXPECT_EQ(unsettled.at("settled"), false);
  EXPECT_EQ(unsettled.at("rise_time_s"), 0.4);

  StepMetrics never_rose;
  never_rose.rise_time_s = kNaN;
  never_rose.settling_time_s = kNaN;
  const nlohmann::json flat = step_metrics_to_json(never_rose);
  EXPECT_FALSE(flat.contains("rise_time_s"));
  EXPECT_FALSE(flat.contains("settling_time_s"));
  EXPECT_EQ(flat.at("rose"), false);

  RunSummary summary;
  summary.duration_s = 20.0;
  summary.robots.push_back({});
  summary.robots.back().name = "leader";
  summary.faults.push_back({"push", "left pushed", 12.0, std::nullopt, 0.5});
  summary.faults.push_back({"push", "right pushed", 14.0, 2.5, 0.4});
  summary.step_responses.linear_pid.metrics = never_settled;
  summary.step_responses.linear_feedforward.metrics = never_rose;
  const nlohmann::json json = summary_to_json(summary);
  EXPECT_EQ(json.dump().find("null"), std::string::npos) << json.dump(2);
  EXPECT_EQ(json.at("faults")[0].at("recovered"), false);
  EXPECT_FALSE(json.at("faults")[0].contains("recovery_time_s"));
  EXPECT_EQ(json.at("faults")[1].at("recovered"), true);
  EXPECT_EQ(json.at("faults")[1].at("recovery_time_s"), 2.5);

  // A metric that should be defined but is not finite stays in, for the check to refuse.
  summary.robots.back().uwb_rmse_m = kNaN;
  EXPECT_EQ(output_error([&] { require_finite_json(summary_to_json(summary), "summary.json"); }),
            "summary.json: robots[leader].uwb_rmse_m is nan");
  summary.robots.back().uwb_rmse_m = 0.1;
  summary.step_responses.linear_pid.metrics.rise_time_s = kInf;  // it rose, yet no finite rise time
  EXPECT_EQ(output_error([&] { require_finite_json(summary_to_json(summary), "summary.json"); }),
            "summary.json: step_responses.linear.with_pid.rise_time_s is inf");
}

// --- the output folder ------------------------------------------------------------------------------

const OutputFiles kPlanSet{{"plan.json", "{}\n"}, {"plan.csv", "t\n0\n"}};
const OutputFiles kRunSet{
    {"plan.json", "{}\n"}, {"plan.csv", "t\n0\n"}, {"robots.csv", "t\n"}, {"summary.json", "{}\n"}};

std::set<std::string> hidden_leftovers(const fs::path& parent) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(parent)) {
    const std::string name = entry.path().filename().string();
    if (name.find(".tmp-") != std::string::npos || name.find(".old-") != std::string::npos) names.insert(name);
  }
  return names;
}

TEST(OutputFolder, APlanIntoAnEarlierRunLeavesOnlyThePlansFiles) {
  const Scratch scratch("replace");
  const fs::path out = scratch.path() / "out";
  write_output_files(out, kRunSet);
  EXPECT_EQ(listing(out),
            (std::set<std::string>{".formation-output", "plan.csv", "plan.json", "robots.csv", "summary.json"}));
  const std::vector<std::string> names = write_output_files(out, kPlanSet);
  EXPECT_EQ(names, (std::vector<std::string>{(out / "plan.json").string(), (out / "plan.csv").string()}));
  EXPECT_EQ(listing(out), (std::set<std::string>{".formation-output", "plan.csv", "plan.json"}));
  EXPECT_EQ(read(out / "plan.csv"), "t\n0\n");
  EXPECT_TRUE(hidden_leftovers(scratch.path()).empty());
}

TEST(OutputFolder, NewFoldersAndTheirParentsAreCreated) {
  const Scratch scratch("parents");
  const fs::path out = scratch.path() / "a" / "b" / "out";
  write_output_files(out, kPlanSet);
  EXPECT_TRUE(fs::is_regular_file(out / "plan.json"));
  EXPECT_TRUE(fs::is_regular_file(out / kOutputMarker));
}

TEST(OutputFolder, AFailedWriteLeavesTheOldFolderAndNoTemporaryFolder) {
  const Scratch scratch("failed");
  const fs::path out = scratch.path() / "out";
  write_output_files(out, kRunSet);
  const std::string before = read(out / "robots.csv");
  // The second file cannot be created (its "folder" is the first file): the set fails half-way.
  const OutputFiles broken{{"plan.json", "{\"new\": 1}\n"}, {"plan.json/inside", "x"}};
  const std::string message = output_error([&] { write_output_files(out, broken); });
  EXPECT_NE(message.find((out / "plan.json/inside").string()), std::string::npos) << message;
  EXPECT_EQ(listing(out),
            (std::set<std::string>{".formation-output", "plan.csv", "plan.json", "robots.csv", "summary.json"}));
  EXPECT_EQ(read(out / "plan.json"), "{}\n");
  EXPECT_EQ(read(out / "robots.csv"), before);
  EXPECT_TRUE(hidden_leftovers(scratch.path()).empty());

  // A new folder that fails is not created, nor are the parents made for it.
  const fs::path fresh = scratch.path() / "p" / "q" / "fresh";
  static_cast<void>(output_error([&] { write_output_files(fresh, broken); }));
  EXPECT_FALSE(fs::exists(scratch.path() / "p"));
  EXPECT_TRUE(hidden_leftovers(scratch.path()).empty());
}

TEST(OutputFolder, AStageThatIsNotCommittedIsRemoved) {
  const Scratch scratch("stage");
  const fs::path out = scratch.path() / "out";
  write_output_files(out, kPlanSet);
  fs::path staged;
  {
    OutputStage stage(out);
    staged = stage.path();
    EXPECT_EQ(staged.parent_path(), out.parent_path());
    EXPECT_EQ(staged.filename().string().rfind(".out.tmp-", 0), 0U) << staged;
    EXPECT_TRUE(is_output_stage(staged));
    // Another process (the DDS world under `formation launch`) adds its files to the stage.
    write_output_files(staged, kRunSet);
    EXPECT_TRUE(fs::is_regular_file(staged / "robots.csv"));
  }
  EXPECT_FALSE(fs::exists(staged));
  EXPECT_EQ(listing(out), (std::set<std::string>{".formation-output", "plan.csv", "plan.json"}));

  {
    // The world streams robots.csv into the launch's stage it joins: its commit and its end leave the
    // stage to its owner.
    OutputStage owner(out);
    {
      const std::unique_ptr<OutputStage> joined = open_output_stage(owner.path());
      EXPECT_EQ(joined->path(), owner.path());
      StreamedFile rows(*joined, "robots.csv", joined->shown_dir());
      rows.stream() << "t\n0\n";
      rows.close();
      joined->commit();
      EXPECT_EQ(joined->files(), std::vector<std::string>{(owner.path() / "robots.csv").string()});
    }
    EXPECT_TRUE(is_output_stage(owner.path()));
    EXPECT_TRUE(fs::is_regular_file(owner.path() / "robots.csv"));
    EXPECT_EQ(listing(out), (std::set<std::string>{".formation-output", "plan.csv", "plan.json"}));
  }
  EXPECT_TRUE(hidden_leftovers(scratch.path()).empty()) << "the owner's stage is removed";

  OutputStage stage(out);
  write_output_files(stage.path(), kRunSet);
  stage.commit();
  EXPECT_FALSE(is_output_stage(out));
  EXPECT_EQ(listing(out),
            (std::set<std::string>{".formation-output", "plan.csv", "plan.json", "robots.csv", "summary.json"}));
  EXPECT_TRUE(hidden_leftovers(scratch.path()).empty());
}

TEST(OutputFolder, AStreamedFileLandsWithTheStageOrNotAtAll) {
  const Scratch scratch("streamed");
  const fs::path out = scratch.path() / "out";
  std::string rows;
  for (int i = 0; i < 100000; ++i) rows += std::to_string(i) + ",row\n";  // several stream buffers' worth
  {
    OutputStage stage(out);
    StreamedFile csv(stage, "robots.csv", out);
    csv.stream() << rows;
    csv.close();
    // The stage lists what it holds, streamed or written, in the order each was added.
    EXPECT_EQ(stage.write(kPlanSet),
              (std::vector<std::string>{(out / "robots.csv").string(), (out / "plan.json").string(),
                                        (out / "plan.csv").string()}));
    stage.commit();
  }
  std::ifstream in(out / "robots.csv", std::ios::binary);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), rows);
  EXPECT_EQ(listing(out), (std::set<std::string>{".formation-output", "plan.csv", "plan.json", "robots.csv"}));
  // Not committed (the run failed half way): the folder keeps its earlier set, and nothing is left over.
  {
    OutputStage stage(out);
    StreamedFile csv(stage, "robots.csv", out);
    csv.stream() << "half a run";
  }
  EXPECT_EQ(listing(out), (std::set<std::string>{".formation-output", "plan.csv", "plan.json", "robots.csv"}));
  EXPECT_TRUE(hidden_leftovers(scratch.path()).empty());
  // A file that cannot be created is refused with its name.
  OutputStage stage(out);
  fs::create_directory(stage.path() / "taken");
  EXPECT_EQ(output_error([&] {
              StreamedFile blocked(stage, "taken", out);
            }).rfind((out / "taken").string() + ": cannot be written", 0),
            0U);
}

TEST(OutputFolder, StagesOfAProcessThatDiedAreRemovedByTheNextWrite) {
  const Scratch scratch("abandoned");
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ASSERT_EQ(::waitpid(child, nullptr, 0), child);  // a pid that no longer exists
  const fs::path abandoned = scratch.path() / (".out.tmp-" + std::to_string(child));
  const fs::path foreign = scratch.path() / (".out.tmp-" + std::to_string(child) + "-1");
  const fs::path other = scratch.path() / (".other.tmp-" + std::to_string(child));
  for (const fs::path& dir : {abandoned, foreign, other}) fs::create_directories(dir);
  write(abandoned / std::string(kOutputMarker), "");
  write(other / std::string(kOutputMarker), "");
  write(foreign / "notes.txt", "not ours");
  write_output_files(scratch.path() / "out", kPlanSet);
  EXPECT_FALSE(fs::exists(abandoned)) << "a marked stage of a dead process";
  EXPECT_TRUE(fs::exists(foreign)) << "a folder without a marker is never removed";
  EXPECT_TRUE(fs::exists(other)) << "the stage of another output folder";
}

TEST(OutputFolder, DangerousOrForeignTargetsAreRefusedAndLeftAlone) {
  const Scratch scratch("refuse");
  const fs::path& dir = scratch.path();
  const auto refused = [](const fs::path& out, const fs::path& scenario = {}) {
    return output_error([&] { check_output_dir(out, scenario); });
  };
  EXPECT_EQ(refused("/"), "--out /: is the root folder; choose an empty or new folder");
  {
    const fs::path previous = fs::current_path();
    fs::create_directories(dir / "cwd" / "inner");
    fs::current_path(dir / "cwd" / "inner");
    EXPECT_EQ(refused("."), "--out .: is the working folder; choose an empty or new folder");
    EXPECT_NE(refused("..").find("holds the working folder"), std::string::npos) << refused("..");
    EXPECT_NE(refused(dir / "cwd").find("holds the working folder"), std::string::npos);
    fs::current_path(previous);
  }
  if (const char* home = std::getenv("HOME"); home != nullptr && fs::is_directory(home)) {
    EXPECT_NE(refused(home).find("is a home folder"), std::string::npos);
  }

  fs::create_directories(dir / "examples");
  write(dir / "examples" / "s.yaml", "sim: {dt: 0.1}\n");
  EXPECT_EQ(refused(dir / "examples", dir / "examples" / "s.yaml"),
            "--out " + (dir / "examples").string() + ": is the folder of the scenario file " +
                (dir / "examples" / "s.yaml").string() + "; choose an empty or new folder");
  EXPECT_NE(refused(dir, dir / "examples" / "s.yaml").find("holds the scenario file"), std::string::npos);

  fs::create_directories(dir / "mine");
  write(dir / "mine" / "thesis.tex", "precious");
  EXPECT_EQ(refused(dir / "mine"), "--out " + (dir / "mine").string() +
                                       ": holds files that are not a formation output (it has no .formation-output "
                                       "marker); choose an empty or new folder");
  // Folders of the user's that hold only names a formation output has are theirs all the same.
  fs::create_directories(dir / "notes" / "logs");
  write(dir / "notes" / "logs" / "monday.log", "lab notes");
  fs::create_directories(dir / "site");
  write(dir / "site" / "report.html", "<html>mine</html>");
  write(dir / "site" / "summary.json", "{}");
  for (const char* folder : {"notes", "site"}) {
    EXPECT_NE(refused(dir / folder).find("holds files that are not a formation output"), std::string::npos) << folder;
    static_cast<void>(output_error([&] { write_output_files(dir / folder, kPlanSet); }));
  }
  EXPECT_EQ(read(dir / "notes" / "logs" / "monday.log"), "lab notes");
  EXPECT_EQ(read(dir / "site" / "report.html"), "<html>mine</html>");
  EXPECT_EQ(listing(dir / "site"), (std::set<std::string>{"report.html", "summary.json"}));
  static_cast<void>(output_error([&] { write_output_files(dir / "mine", kPlanSet); }));
  EXPECT_EQ(read(dir / "mine" / "thesis.tex"), "precious");
  EXPECT_EQ(listing(dir / "mine"), (std::set<std::string>{"thesis.tex"}));

  write(dir / "file", "a file");
  EXPECT_EQ(refused(dir / "file"), "--out " + (dir / "file").string() + ": exists and is not a folder");
  EXPECT_EQ(refused(dir / "file" / "out"), "--out " + (dir / "file" / "out").string() +
                                               ": cannot be created: " + (dir / "file").string() + " is not a folder");
  EXPECT_EQ(read(dir / "file"), "a file");
  EXPECT_TRUE(hidden_leftovers(dir).empty());
}

TEST(OutputFolder, EmptyAndMarkedFoldersMayBeReplaced) {
  const Scratch scratch("accept");
  const fs::path& dir = scratch.path();
  fs::create_directories(dir / "empty");
  check_output_dir(dir / "empty");
  check_output_dir(dir / "new");
  write_output_files(dir / "empty", kPlanSet);
  EXPECT_EQ(listing(dir / "empty"), (std::set<std::string>{".formation-output", "plan.csv", "plan.json"}));
  write_output_files(dir / "empty", kPlanSet);
  // The marker makes any folder replaceable.
  fs::create_directories(dir / "marked");
  write(dir / "marked" / std::string(kOutputMarker), "");
  write(dir / "marked" / "notes.txt", "");
  check_output_dir(dir / "marked");
}

}  // namespace
}  // namespace formation::io
