// report.html of `formation localize`: three figures as inline SVG, readable offline and without a script.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "formation/io/html_text.hpp"
#include "formation/io/localize_files.hpp"

namespace formation::io {

namespace {

constexpr double kWidth = 640.0;
constexpr double kHeight = 400.0;
constexpr double kMargin = 40.0;
constexpr std::size_t kMaxPoints = 3000;  // per polyline: enough for the eye, small enough for a browser


std::string fixed(double v, int digits = 3) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

// A linear map of a box of data onto the plot area, y up; `equal` keeps one scale on both axes (the map).
struct Frame {
  double x0, x1, y0, y1, sx, sy;
  Frame(double xmin, double xmax, double ymin, double ymax, bool equal) {
    if (!(xmax > xmin)) xmax = xmin + 1.0;
    if (!(ymax > ymin)) ymax = ymin + 1.0;
    x0 = xmin;
    x1 = xmax;
    y0 = ymin;
    y1 = ymax;
    sx = (kWidth - 2 * kMargin) / (xmax - xmin);
    sy = (kHeight - 2 * kMargin) / (ymax - ymin);
    if (equal) sx = sy = std::min(sx, sy);
  }
  [[nodiscard]] double px(double x) const { return kMargin + (x - x0) * sx; }
  [[nodiscard]] double py(double y) const { return kHeight - kMargin - (y - y0) * sy; }
};

std::string polyline(const std::vector<double>& xs, const std::vector<double>& ys, const Frame& f,
                     const std::string& colour) {
  if (xs.empty()) return "";
  const std::size_t step = std::max<std::size_t>(1, xs.size() / kMaxPoints);
  std::string points;
  for (std::size_t i = 0; i < xs.size(); i += step) points += fixed(f.px(xs[i]), 1) + "," + fixed(f.py(ys[i]), 1) + " ";
  return "<polyline fill=\"none\" stroke=\"" + colour + "\" stroke-width=\"1.2\" points=\"" + points + "\"/>\n";
}

std::string axes(const Frame& f, const std::string& x_label, const std::string& y_label) {
  std::string s = "<rect x=\"" + fixed(kMargin, 0) + "\" y=\"" + fixed(kMargin, 0) + "\" width=\"" +
                  fixed(kWidth - 2 * kMargin, 0) + "\" height=\"" + fixed(kHeight - 2 * kMargin, 0) +
                  "\" fill=\"none\" stroke=\"#bbb\"/>\n";
  s += "<text x=\"" + fixed(kWidth / 2, 0) + "\" y=\"" + fixed(kHeight - 8, 0) + "\" text-anchor=\"middle\">" +
       x_label + " (" + fixed(f.x0, 2) + " to " + fixed(f.x1, 2) + ")</text>\n";
  s += "<text x=\"10\" y=\"" + fixed(kMargin - 12, 0) + "\">" + y_label + " (" + fixed(f.y0, 2) + " to " +
       fixed(f.y1, 2) + ")</text>\n";
  return s;
}

std::string svg(const std::string& body) {
  return "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 " + fixed(kWidth, 0) + " " + fixed(kHeight, 0) +
         "\" width=\"" + fixed(kWidth, 0) + "\" height=\"" + fixed(kHeight, 0) + "\">\n" + body + "</svg>\n";
}

std::string map_figure(const Scenario& scenario, const LocalizeOutcome& o) {
  std::vector<double> ex, ey, tx, ty;
  for (const EstimateRow& e : o.replay.estimates) {
    ex.push_back(e.x);
    ey.push_back(e.y);
  }
  for (const TruthSample& t : o.truth_track) {
    tx.push_back(t.x);
    ty.push_back(t.y);
  }
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  const auto extend = [&](double x, double y) {
    xmin = std::min(xmin, x);
    xmax = std::max(xmax, x);
    ymin = std::min(ymin, y);
    ymax = std::max(ymax, y);
  };
  for (const Eigen::Vector3d& a : scenario.uwb.anchors) extend(a.x(), a.y());
  for (std::size_t i = 0; i < ex.size(); ++i) extend(ex[i], ey[i]);
  const Frame f(xmin, xmax, ymin, ymax, true);
  std::string body = axes(f, "x [m]", "y [m]");
  body += polyline(tx, ty, f, "#888");
  body += polyline(ex, ey, f, "#1f77b4");
  for (std::size_t i = 0; i < scenario.uwb.anchors.size(); ++i) {
    const Eigen::Vector3d& a = scenario.uwb.anchors[i];
    body += "<rect x=\"" + fixed(f.px(a.x()) - 4, 1) + "\" y=\"" + fixed(f.py(a.y()) - 4, 1) +
            "\" width=\"8\" height=\"8\" fill=\"#d62728\"/><text x=\"" + fixed(f.px(a.x()) + 6, 1) + "\" y=\"" +
            fixed(f.py(a.y()) - 6, 1) + "\">" + std::to_string(i) + "</text>\n";
  }
  return svg(body);
}

std::string error_figure(const TruthComparison& c) {
  if (c.errors.empty()) return "";
  const double top = *std::max_element(c.errors.begin(), c.errors.end());
  const Frame f(c.times.front(), c.times.back(), 0.0, top, false);
  return svg(axes(f, "t [s]", "position error [m]") + polyline(c.times, c.errors, f, "#1f77b4"));
}

// One small histogram of a channel's residuals over [−0.5, 1] m: where the bias and the NLOS tail show.
std::string histogram(const ChannelSummary& c) {
  constexpr int kBins = 30;
  constexpr double kLow = -0.5;
  constexpr double kHigh = 1.0;
  std::vector<int> counts(kBins, 0);
  for (const double r : c.residuals) {
    const int bin = static_cast<int>(std::floor((std::clamp(r, kLow, kHigh - 1e-9) - kLow) / (kHigh - kLow) * kBins));
    ++counts[static_cast<std::size_t>(bin)];
  }
  const int top = std::max(1, *std::max_element(counts.begin(), counts.end()));
  constexpr double w = 240.0;
  constexpr double h = 90.0;
  std::string body;
  for (int i = 0; i < kBins; ++i) {
    const double bar = h * counts[static_cast<std::size_t>(i)] / top;
    body += "<rect x=\"" + fixed(i * w / kBins, 1) + "\" y=\"" + fixed(h - bar + 14, 1) + "\" width=\"" +
            fixed(w / kBins - 0.5, 1) + "\" height=\"" + fixed(bar, 1) + "\" fill=\"#1f77b4\"/>";
  }
  const double zero = (0.0 - kLow) / (kHigh - kLow) * w;
  body += "<line x1=\"" + fixed(zero, 1) + "\" x2=\"" + fixed(zero, 1) + "\" y1=\"14\" y2=\"" + fixed(h + 14, 1) +
          "\" stroke=\"#d62728\"/>";
  body += "<text x=\"0\" y=\"10\" font-size=\"10\">tag " + std::to_string(c.tag) + " anchor " +
          std::to_string(c.anchor) + ": " + std::to_string(c.residuals.size()) + " ranges, bias " + fixed(c.bias) +
          " m</text>";
  return "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + fixed(w, 0) + "\" height=\"" + fixed(h + 16, 0) +
         "\">" + body + "</svg>\n";
}

}  // namespace

std::string localize_report_html(const Scenario& scenario, const LocalizeOutcome& o, const std::string& title) {
  std::string html = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + escape_html(title) +
                     "</title>\n<style>body{font-family:sans-serif;margin:1em 2em}svg{margin:4px}"
                     "text{font-size:12px}</style></head><body>\n<h1>" +
                     escape_html(title) + "</h1>\n<p>" + std::to_string(o.ranges) + " ranges" +
                     (o.with_odometry ? " with odometry" : " without odometry") + ", ekf.update " +
                     to_string(scenario.ekf.update) + ", " + std::to_string(o.replay.reinitializations) +
                     " re-initialisations.";
  if (o.truth && o.truth->compared > 0) {
    html += " Against the truth: position RMSE " + fixed(o.truth->rmse) + " m, median " + fixed(o.truth->median) +
            " m, p95 " + fixed(o.truth->p95) + " m, max " + fixed(o.truth->max) + " m.";
  }
  html += "</p>\n<h2>Estimate (blue) and truth (grey) with the anchors</h2>\n" + map_figure(scenario, o);
  if (o.truth) html += "<h2>Position error over time</h2>\n" + error_figure(*o.truth);
  html += "<h2>Range residuals (measured − predicted, m, over −0.5 to 1) per tag and anchor</h2>\n<div>";
  for (const ChannelSummary& c : o.replay.channels) html += histogram(c);
  return html + "</div>\n</body></html>\n";
}

}  // namespace formation::io
