// render_report and write_report: the page is complete, the data survive the trip into the page, and
// nothing in the data can break out of the <script> element that holds it.

#include "formation/report/report.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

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

}  // namespace
