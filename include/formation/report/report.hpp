#pragma once
// The HTML report of a plan or a run: one self-contained page that opens from disk with no network.
// It holds the equivalent of every figure of the paper (Fig. 5-15), a playback of the formation, and the
// scenario and summary metrics as tables.
//
// The page (report/template.html, report.js, report.css) and the plotting library (plotly.js, pinned in
// report/package-lock.json) are embedded in this library at build time, so nothing is read at run time
// and nothing is fetched when the page is viewed. The data arrive as one JSON object; its layout is
// documented in report/report.js (`kind`, `title`, `scenario`, `plan`, `start`, `goal`, `anchors`,
// `robots`, `pairs`, `series`, `pair_errors`, and for runs `step_responses` and `summary`).

#include <filesystem>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace formation::report {

/// Renders the report page for `data`. Throws std::invalid_argument if `data` is not an object, or has no
/// "kind" equal to "plan" or "run". Floating-point values are written with 7 significant digits (the
/// report is for viewing; the CSV/JSON outputs keep full precision); NaN and infinities become null and
/// are shown as "—". The JSON is escaped so that it cannot close the <script> element that holds it.
[[nodiscard]] std::string render_report(const nlohmann::json& data);

/// Writes render_report(data) to `file`, replacing it. Throws std::runtime_error naming the file if it
/// cannot be written.
void write_report(const std::filesystem::path& file, const nlohmann::json& data);

/// The version of the embedded plotting library ("plotly.js 4.1.2"), for logs and --version.
[[nodiscard]] std::string_view plotting_library_version() noexcept;

}  // namespace formation::report
