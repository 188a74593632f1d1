#include "formation/report/report.hpp"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <string_view>

#include "formation/io/html_text.hpp"

namespace formation::report {

namespace detail {
// Defined in the file that report/CMakeLists.txt generates: the page's files and plotly's bundle,
// embedded with the assembler's .incbin directive.
std::string_view embedded_template() noexcept;
std::string_view embedded_css() noexcept;
std::string_view embedded_script() noexcept;
std::string_view embedded_plotly() noexcept;
}  // namespace detail

namespace {

/// Significant digits kept in the page's copy of the data: well below what a plot can show, and it keeps
/// a run of ~2 000 samples per series quick to load.
constexpr int kSignificantDigits = 7;

double round_significant(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.*g", kSignificantDigits, value);
  return std::strtod(buffer, nullptr);
}

/// Rounds every floating-point number in place and replaces NaN and infinities by null.
void compact_numbers(nlohmann::json& node) {
  if (node.is_number_float()) {
    const double value = node.get<double>();
    if (std::isfinite(value)) {
      node = round_significant(value);
    } else {
      node = nullptr;
    }
  } else if (node.is_structured()) {
    for (auto& child : node) compact_numbers(child);
  }
}

/// The JSON text for a <script type="application/json"> block. '<' can only occur inside JSON strings, where
/// \u003c means the same character, so no "</script" or "<!--" can ever end or confuse the element.
std::string embeddable_json(const nlohmann::json& data) {
  const std::string text = data.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  std::string out;
  out.reserve(text.size() + text.size() / 64);
  for (const char c : text) {
    if (c == '<') {
      out += "\\u003c";
    } else {
      out += c;
    }
  }
  return out;
}


/// True if `text` contains "</script" in any letter case: inlined code must not, or it would end its element.
bool contains_script_end(std::string_view text) {
  constexpr std::string_view needle = "</script";
  for (std::size_t at = text.find("</"); at != std::string_view::npos; at = text.find("</", at + 1)) {
    if (text.size() - at < needle.size()) return false;
    std::size_t i = 2;
    while (i < needle.size() && std::tolower(static_cast<unsigned char>(text[at + i])) == needle[i]) ++i;
    if (i == needle.size()) return true;
  }
  return false;
}

std::string_view checked_script(std::string_view code, std::string_view name) {
  if (contains_script_end(code)) {
    throw std::logic_error("embedded " + std::string(name) + " contains \"</script\" and cannot be inlined");
  }
  return code;
}

}  // namespace

std::string render_report(const nlohmann::json& data) {
  if (!data.is_object()) throw std::invalid_argument("report data: expected a JSON object");
  const auto kind = data.find("kind");
  // Compared as a string, not as a json built from each literal (which GCC 12's -Warray-bounds misreads).
  const std::string* kind_name =
      kind != data.end() && kind->is_string() ? &kind->get_ref<const std::string&>() : nullptr;
  if (kind_name == nullptr || (*kind_name != "plan" && *kind_name != "run")) {
    throw std::invalid_argument("report data: \"kind\" must be \"plan\" or \"run\"");
  }
  std::string title = "formation report";
  if (const auto it = data.find("title"); it != data.end() && it->is_string()) title = it->get<std::string>();

  nlohmann::json compact = data;
  compact_numbers(compact);
  const std::string json = embeddable_json(compact);
  const std::string_view plotly = checked_script(detail::embedded_plotly(), "plotly.js");
  const std::string_view script = checked_script(detail::embedded_script(), "report.js");
  const std::string_view css = detail::embedded_css();

  // One pass over the template: each {{NAME}} is replaced, and what is inserted is never scanned again.
  const std::string_view page = detail::embedded_template();
  std::string out;
  out.reserve(page.size() + plotly.size() + script.size() + css.size() + json.size() + title.size() * 2);
  std::size_t from = 0;
  while (true) {
    const std::size_t open = page.find("{{", from);
    if (open == std::string_view::npos) break;
    const std::size_t close = page.find("}}", open + 2);
    if (close == std::string_view::npos) break;
    const std::string_view name = page.substr(open + 2, close - open - 2);
    std::string_view replacement;
    std::string escaped;
    if (name == "TITLE") {
      escaped = io::escape_html(title);
      replacement = escaped;
    } else if (name == "CSS") {
      replacement = css;
    } else if (name == "PLOTLY") {
      replacement = plotly;
    } else if (name == "SCRIPT") {
      replacement = script;
    } else if (name == "DATA") {
      replacement = json;
    } else {
      out.append(page.substr(from, close + 2 - from));  // not a placeholder: keep it as written
      from = close + 2;
      continue;
    }
    out.append(page.substr(from, open - from));
    out.append(replacement);
    from = close + 2;
  }
  out.append(page.substr(from));
  return out;
}

void write_report(const std::filesystem::path& file, const nlohmann::json& data) {
  const std::string page = render_report(data);
  errno = 0;
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) {
    const int error = errno;
    throw std::runtime_error("cannot open report file '" + file.string() +
                             "' for writing: " + (error != 0 ? std::strerror(error) : "unknown error"));
  }
  out.write(page.data(), static_cast<std::streamsize>(page.size()));
  out.close();
  if (!out) throw std::runtime_error("cannot write report file '" + file.string() + "'");
}

std::string_view plotting_library_version() noexcept { return FORMATION_REPORT_PLOTLY_VERSION; }

}  // namespace formation::report
