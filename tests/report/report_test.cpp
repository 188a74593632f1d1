// render_report and write_report: the page is complete, the data survive the trip into the page, and
// nothing in the data can break out of the <script> element that holds it. report_data's `swarm`: absent
// up to kMaxDrawnRobots robots, and above every robot's rounded true pose (run) or reference (plan) at
// each frame. RunSession: its files are those of the writers it gathers, in the order the commands list
// them, whether it streams into a stage or keeps them in memory.

#include "formation/report/report.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include "formation/io/run_files.hpp"
#include "formation/io/run_output.hpp"
#include "formation/report/report_data.hpp"
#include "formation/report/run_session.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/simulator.hpp"

namespace {

using nlohmann::json;

json minimal(const std::string& kind) {
  return {{"kind", kind}, {"title", "test"}, {"robots", {"leader"}}, {"series", {{"leader", {{"t", {0.0, 1.0}}}}}}};
}

std::size_t count(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (std::size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++n;
  return n;
}

/// The text of the data element, parsed back.
json embedded_data(const std::string& page) {
  const std::string open = "<script type=\"application/json\" id=\"formation-data\">";
  const std::size_t begin = page.find(open);
  EXPECT_NE(begin, std::string::npos);
  const std::size_t from = begin + open.size();
  const std::size_t end = page.find("</script>", from);
  EXPECT_NE(end, std::string::npos);
  return json::parse(page.substr(from, end - from));
}

TEST(Report, RejectsDataWithoutAKnownKind) {
  EXPECT_THROW((void)formation::report::render_report(json::array()), std::invalid_argument);
  EXPECT_THROW((void)formation::report::render_report(json{{"title", "no kind"}}), std::invalid_argument);
  EXPECT_THROW((void)formation::report::render_report(json{{"kind", "replay"}}), std::invalid_argument);
  EXPECT_THROW((void)formation::report::render_report(json{{"kind", 3}}), std::invalid_argument);
  EXPECT_NO_THROW((void)formation::report::render_report(minimal("plan")));
  EXPECT_NO_THROW((void)formation::report::render_report(minimal("run")));
}

TEST(Report, PageIsSelfContained) {
  const std::string page = formation::report::render_report(minimal("run"));
  EXPECT_EQ(page.rfind("<!DOCTYPE html>", 0), 0U);
  for (const char* placeholder : {"{{TITLE}}", "{{CSS}}", "{{PLOTLY}}", "{{SCRIPT}}", "{{DATA}}"}) {
    EXPECT_EQ(count(page, placeholder), 0U) << placeholder << " was left in the page";
  }
  // The plotting library and the page's script are inlined: no external scripts, styles or fonts.
  EXPECT_NE(page.find("* plotly.js"), std::string::npos);
  EXPECT_NE(page.find("window.formationReport"), std::string::npos);
  EXPECT_EQ(count(page, "<script src"), 0U);
  EXPECT_EQ(count(page, "<link"), 0U);
  EXPECT_EQ(count(page, "</script>"), 3U);  // data, plotly, report.js
  EXPECT_GT(page.size(), 1'000'000U);
}

TEST(Report, DataCannotCloseTheScriptElement) {
  json data = minimal("plan");
  const std::string hostile = "</script><script>alert(1)</script><!-- <script> </SCRIPT >";
  data["scenario"] = {{"name", hostile}};
  data["title"] = "a <b>bold</b> & \"quoted\" title";
  const std::string page = formation::report::render_report(data);
  EXPECT_EQ(count(page, "</script>"), 3U);
  EXPECT_EQ(count(page, "</SCRIPT"), 0U);
  EXPECT_EQ(count(page, "alert(1)"), 1U);
  EXPECT_EQ(embedded_data(page)["scenario"]["name"], hostile);
  EXPECT_NE(page.find("<title>a &lt;b&gt;bold&lt;/b&gt; &amp; &quot;quoted&quot; title</title>"), std::string::npos);
}

TEST(Report, NumbersAreRoundedAndNonFiniteBecomesNull) {
  json data = minimal("run");
  data["summary"] = {{"nan", std::numeric_limits<double>::quiet_NaN()},
                     {"inf", -std::numeric_limits<double>::infinity()},
                     {"pi", 3.14159265358979},
                     {"small", 1.234567891e-7},
                     {"count", 42},
                     {"nested", {{"values", {0.1 + 0.2, 2.0 / 3.0}}}}};
  const json back = embedded_data(formation::report::render_report(data));
  EXPECT_TRUE(back["summary"]["nan"].is_null());
  EXPECT_TRUE(back["summary"]["inf"].is_null());
  EXPECT_DOUBLE_EQ(back["summary"]["pi"].get<double>(), 3.141593);
  EXPECT_DOUBLE_EQ(back["summary"]["small"].get<double>(), 1.234568e-7);
  EXPECT_EQ(back["summary"]["count"], 42);
  EXPECT_TRUE(back["summary"]["count"].is_number_integer());
  EXPECT_DOUBLE_EQ(back["summary"]["nested"]["values"][0].get<double>(), 0.3);
  EXPECT_DOUBLE_EQ(back["summary"]["nested"]["values"][1].get<double>(), 0.6666667);
  EXPECT_EQ(back["kind"], "run");
  EXPECT_EQ(back["series"]["leader"]["t"], json({0.0, 1.0}));
}

TEST(Report, InvalidUtf8IsReplacedNotThrown) {
  json data = minimal("plan");
  data["title"] = std::string("bad \xff byte");
  EXPECT_NO_THROW((void)formation::report::render_report(data));
}

TEST(Report, WriteReportWritesTheRenderedPage) {
  const auto file = std::filesystem::temp_directory_path() / "formation_report_test.html";
  const json data = minimal("plan");
  formation::report::write_report(file, data);
  std::ifstream in(file, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), formation::report::render_report(data));
  std::filesystem::remove(file);
}

TEST(Report, WriteReportNamesTheFileItCannotWrite) {
  const auto file = std::filesystem::temp_directory_path() / "formation_no_such_dir" / "sub" / "report.html";
  try {
    formation::report::write_report(file, minimal("plan"));
    FAIL() << "write_report should have thrown";
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find(file.string()), std::string::npos) << error.what();
  }
}

TEST(Report, NamesThePlottingLibrary) {
  EXPECT_EQ(formation::report::plotting_library_version().rfind("plotly.js ", 0), 0U);
}

// ---------------------------------------------------------------------------------------------------------
// The swarm: every robot's pose at a few frames, for formations larger than the report's series.

namespace report = formation::report;

/// A grid of `robots` robots (the leader and robots - 1 followers), run for `duration` seconds.
formation::Scenario grid(int robots, double duration) {
  formation::Scenario s;
  s.leader.start = {0.0, 0.0, 0.0};
  s.leader.goal = {20.0, 3.0, 0.0};
  s.formation.shape = formation::FormationShape::grid;
  s.formation.count = robots - 1;
  s.formation.columns = 8;
  s.formation.spacing = 3.0;
  s.sim.duration = duration;
  return s;
}

struct RunData {
  formation::Plan plan;
  formation::SimResult result;  // every step, to compare with what the report kept
  json data;
};

RunData run_of(const formation::Scenario& scenario) {
  RunData run{formation::plan_scenario(scenario), {}, {}};
  run.result = formation::simulate(scenario, run.plan, {}, 1);
  report::DrawnRun drawn(run.plan, run.result.times.size());
  formation::replay(run.result, drawn);
  run.data = report::run_report_data({scenario, {}}, run.plan, drawn,
                                     formation::summarize(scenario, run.plan, run.result), "t");
  return run;
}

// Half a rounding step, and a little for the binary representation.
constexpr double kPositionTolerance = report::kSwarmPositionStep / 2 + 1e-9;
constexpr double kHeadingTolerance = report::kSwarmHeadingStep / 2 + 1e-9;

/// The swarm has `frames` rows of x, y and heading with one value per robot.
void expect_shape(const json& swarm, std::size_t frames, std::size_t robots) {
  ASSERT_TRUE(swarm.is_object());
  ASSERT_EQ(swarm["t"].size(), frames);
  for (const char* key : {"x", "y", "heading"}) {
    ASSERT_TRUE(swarm[key].is_array()) << key;
    ASSERT_EQ(swarm[key].size(), frames) << key;
    for (const json& row : swarm[key]) ASSERT_EQ(row.size(), robots) << key;
  }
}

/// Each value is a whole number of rounding steps (1 mm, 1 mrad).
void expect_rounded(const json& swarm) {
  for (const auto& [key, step] :
       {std::pair{"x", report::kSwarmPositionStep}, std::pair{"y", report::kSwarmPositionStep},
        std::pair{"heading", report::kSwarmHeadingStep}}) {
    for (const json& row : swarm[key]) {
      for (const json& value : row) {
        const double v = value.get<double>();
        ASSERT_NEAR(v / step, std::round(v / step), 1e-6) << key << " " << v;
      }
    }
  }
}

/// The page's copy of the swarm's positions and headings is the data's, digit for digit.
void expect_kept_by_the_page(const json& data) {
  const json page = embedded_data(report::render_report(data))["swarm"];
  for (const char* key : {"x", "y", "heading"}) EXPECT_EQ(page[key], data["swarm"][key]) << key;
}

TEST(ReportSwarm, FramesAreEvenlySpacedFromFirstToLast) {
  EXPECT_TRUE(report::swarm_frames(1000, report::kMaxDrawnRobots).empty());
  EXPECT_TRUE(report::swarm_frames(1000, 1).empty());
  EXPECT_TRUE(report::swarm_frames(0, 1000).empty());
  EXPECT_EQ(report::swarm_frames(1, 1000), std::vector<std::size_t>{0});
  EXPECT_EQ(report::swarm_frames(3, 1000), (std::vector<std::size_t>{0, 1, 2}));
  for (const std::size_t robots : {51UL, 1000UL, 10'000UL, 100'000UL, 2'000'000UL}) {
    for (const std::size_t steps : {2UL, 199UL, 1001UL, 30'001UL}) {
      const std::vector<std::size_t> frames = report::swarm_frames(steps, robots);
      const std::size_t want =
          std::min({report::kMaxSwarmFrames, std::max<std::size_t>(2, report::kMaxSwarmNumbers / (3 * robots)), steps});
      ASSERT_EQ(frames.size(), want) << robots << " robots, " << steps << " steps";
      EXPECT_EQ(frames.front(), 0U);
      EXPECT_EQ(frames.back(), steps - 1);
      const double spacing = static_cast<double>(steps - 1) / static_cast<double>(frames.size() - 1);
      for (std::size_t j = 1; j < frames.size(); ++j) {
        EXPECT_LT(frames[j - 1], frames[j]);
        EXPECT_LE(std::abs(static_cast<double>(frames[j] - frames[j - 1]) - spacing), 1.0);
      }
      if (want > 2) {
        EXPECT_LE(3 * frames.size() * robots, report::kMaxSwarmNumbers);
      }
    }
  }
  // 1,000 robots: the most frames; 10,000: as many as 2·10⁶ numbers allow.
  EXPECT_EQ(report::swarm_frames(1001, 1000).size(), 200U);
  EXPECT_EQ(report::swarm_frames(1001, 10'000).size(), 66U);
}

TEST(ReportSwarm, AbsentUpToTheDrawnRobots) {
  const formation::Scenario scenario = grid(static_cast<int>(report::kMaxDrawnRobots), 2.0);
  const RunData run = run_of(scenario);
  ASSERT_EQ(run.plan.robots.size(), report::kMaxDrawnRobots);
  EXPECT_FALSE(run.data.contains("swarm"));
  EXPECT_EQ(run.data["series"].size(), report::kMaxDrawnRobots);
  EXPECT_FALSE(report::plan_report_data({scenario, {}}, run.plan, "t").contains("swarm"));
  const formation::Scenario few = grid(3, 2.0);
  EXPECT_FALSE(report::plan_report_data({few, {}}, formation::plan_scenario(few), "t").contains("swarm"));
}

TEST(ReportSwarm, RunHoldsEveryRobotsTruePoseAtEachFrame) {
  const formation::Scenario scenario = grid(60, 3.0);
  const RunData run = run_of(scenario);
  const std::size_t n = run.plan.robots.size();
  ASSERT_EQ(n, 60U);
  EXPECT_EQ(run.data["series"].size(), report::kMaxDrawnRobots);  // the series stay those of the first 50
  const std::vector<std::size_t> frames = report::swarm_frames(run.result.times.size(), n);
  ASSERT_GE(frames.size(), 2U);
  ASSERT_TRUE(run.data.contains("swarm"));
  const json& swarm = run.data["swarm"];
  expect_shape(swarm, frames.size(), n);
  expect_rounded(swarm);
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const std::size_t k = frames[f];
    EXPECT_EQ(swarm["t"][f].get<double>(), run.result.times[k]) << f;
    for (std::size_t r = 0; r < n; ++r) {
      const formation::Pose2& truth = run.result.robots[r].truth[k];
      ASSERT_NEAR(swarm["x"][f][r].get<double>(), truth.x, kPositionTolerance) << "frame " << f << " robot " << r;
      ASSERT_NEAR(swarm["y"][f][r].get<double>(), truth.y, kPositionTolerance) << "frame " << f << " robot " << r;
      ASSERT_NEAR(swarm["heading"][f][r].get<double>(), truth.heading, kHeadingTolerance)
          << "frame " << f << " robot " << r;
    }
  }
  // The robots move: the last frame differs from the first.
  EXPECT_NE(swarm["x"].front(), swarm["x"].back());
  // The page keeps the rounded values as they are (7 significant digits hold millimetres below 10 km).
  expect_kept_by_the_page(run.data);
}

TEST(ReportSwarm, PlanHoldsEveryRobotsReferenceAtEachFrame) {
  const formation::Scenario scenario = grid(60, 3.0);
  const formation::Plan plan = formation::plan_scenario(scenario);
  const std::size_t n = plan.robots.size();
  ASSERT_EQ(n, 60U);
  const json data = report::plan_report_data({scenario, {}}, plan, "t");
  EXPECT_EQ(data["series"].size(), report::kMaxDrawnRobots);
  const std::vector<std::size_t> frames = report::swarm_frames(plan.times.size(), n);
  ASSERT_GE(frames.size(), 2U);
  ASSERT_TRUE(data.contains("swarm"));
  const json& swarm = data["swarm"];
  expect_shape(swarm, frames.size(), n);
  expect_rounded(swarm);
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const double t = plan.times[frames[f]];
    EXPECT_EQ(swarm["t"][f].get<double>(), t) << f;
    for (std::size_t r = 0; r < n; ++r) {
      const formation::ReferenceState ref = formation::reference_at(plan, r, t);
      ASSERT_NEAR(swarm["x"][f][r].get<double>(), ref.x, kPositionTolerance) << "frame " << f << " robot " << r;
      ASSERT_NEAR(swarm["y"][f][r].get<double>(), ref.y, kPositionTolerance) << "frame " << f << " robot " << r;
      ASSERT_NEAR(swarm["heading"][f][r].get<double>(), ref.heading, kHeadingTolerance)
          << "frame " << f << " robot " << r;
    }
  }
  expect_kept_by_the_page(data);
}

TEST(ReportSwarm, DrawnRunKeepsOnlyTheFrames) {
  // Its memory is frames × robots, whatever the duration: the same frame count for a short and a long run.
  const formation::Scenario scenario = grid(60, 1.0);
  const formation::Plan plan = formation::plan_scenario(scenario);
  for (const std::size_t steps : {1'000UL, 1'000'000UL}) {
    report::DrawnRun drawn(plan, steps);
    EXPECT_EQ(drawn.swarm_indices(), report::swarm_frames(steps, plan.robots.size()));
    EXPECT_LE(drawn.swarm_indices().size(), report::kMaxSwarmFrames);
  }
}

}  // namespace

namespace {

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace

TEST(RunSession, ItsFilesAreTheWritersOwnInTheCommandsOrderStreamedOrInMemory) {
  formation::io::ScenarioFile file;
  file.scenario.sim.duration = 3.0;
  file.output.rate = 20.0;  // every fifth row, and the last
  const formation::Scenario& scenario = file.scenario;
  const formation::Plan plan = formation::plan_scenario(scenario);
  // The writers on their own, on a recorded run.
  const formation::SimResult result = formation::simulate(scenario, plan);
  const formation::io::RowSelection rows = formation::io::row_selection(file.output, scenario, plan);
  std::ostringstream csv;
  formation::io::write_robots_csv(csv, result, rows);
  formation::io::OutputFiles expected =
      formation::io::run_files(plan, csv.str(), formation::summarize(scenario, plan, result), rows);

  formation::report::RunSession memory(file, plan);
  formation::simulate(scenario, plan, memory);
  static_cast<void>(memory.finish());
  const formation::io::OutputFiles files = memory.files(std::string("t"), {{"dds.json", "{}\n"}});
  ASSERT_EQ(files.size(), 6U);
  for (std::size_t i = 0; i < expected.size(); ++i) EXPECT_EQ(files[i], expected[i]) << files[i].first;
  EXPECT_EQ(files[4].first, "dds.json");
  EXPECT_EQ(files[5].first, "report.html");
  EXPECT_EQ(memory.robots_csv(), csv.str());

  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / ("formation-run-session-" + std::to_string(::getpid())) / "out";
  {
    formation::io::OutputStage stage(out);
    formation::report::RunSession streamed(file, plan, stage);
    formation::simulate(scenario, plan, streamed);
    static_cast<void>(streamed.finish());
    const std::vector<std::string> listed = stage.write(streamed.files(std::nullopt));
    std::vector<std::string> wanted;
    for (const auto& [name, text] : expected) wanted.push_back((out / name).string());
    EXPECT_EQ(listed, wanted);
    stage.commit();
  }
  for (const auto& [name, text] : expected) EXPECT_EQ(read_file(out / name), text) << name;
  std::filesystem::remove_all(out.parent_path());
}
