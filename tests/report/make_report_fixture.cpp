// Renders a synthetic but realistic report data object of three robots, once as a run and once as a plan,
// through formation::report::render_report, so that the report's browser test needs no simulator.
//
//   make_report_fixture RUN.html PLAN.html
//
// The numbers follow the paper's default scenario in shape (cubic y(x) path from 30° to 80°, trapezoidal
// profile, an equilateral triangle of side 10 m, four UWB anchors) but are computed here, independently of
// the planner, with simple closed forms and seeded noise.

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <iostream>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "formation/report/report.hpp"

namespace {

using nlohmann::json;
using Series = std::vector<double>;

constexpr double kPi = std::numbers::pi;
constexpr double kSide = 10.0;      // formation side, m
constexpr double kWheelBase = 0.5;  // m
constexpr double kMaxSpeed = 1.0;   // m/s
constexpr double kMaxAccel = 0.25;  // m/s²
constexpr double kMaxWheel = 1.25;  // m/s: low enough that the outer follower breaks it in the turn
constexpr std::size_t kSamples = 1500;

struct Cubic {
  double a0, a1, a2, a3;
  [[nodiscard]] double y(double x) const { return a0 + x * (a1 + x * (a2 + x * a3)); }
  [[nodiscard]] double dy(double x) const { return a1 + x * (2 * a2 + 3 * x * a3); }
  [[nodiscard]] double ddy(double x) const { return 2 * a2 + 6 * x * a3; }
};

/// y(x) through (x1, y1) and (x2, y2) with slopes tan θ1 and tan θ2 (the paper's eq 1-2).
Cubic fit_cubic(double x1, double y1, double th1, double x2, double y2, double th2) {
  const double m1 = std::tan(th1);
  const double m2 = std::tan(th2);
  const double h = x2 - x1;
  // Hermite form on [x1, x2], expanded around x1 = 0 (the fixture starts at the origin).
  const double a2 = (3 * (y2 - y1) / h - 2 * m1 - m2) / h;
  const double a3 = (m1 + m2 - 2 * (y2 - y1) / h) / (h * h);
  return {y1, m1, a2, a3};
}

struct Robot {
  std::string name;
  double ox, oy;  // offset in the leader frame, m
};

double wrap(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a <= -kPi) a += 2 * kPi;
  return a;
}

Series derivative(const Series& v, const Series& t) {
  Series d(v.size(), 0.0);
  for (std::size_t i = 1; i < v.size(); ++i) d[i] = (v[i] - v[i - 1]) / (t[i] - t[i - 1]);
  if (v.size() > 1) d[0] = d[1];
  return d;
}

json make_data(bool run) {
  std::mt19937 rng(20210607);
  std::normal_distribution<double> unit(0.0, 1.0);

  const double heading1 = 30.0 * kPi / 180.0;
  const double heading2 = 80.0 * kPi / 180.0;
  const Cubic path = fit_cubic(0, 0, heading1, 100, 40, heading2);

  // Arc length s(x) by the trapezoidal rule on a fine grid (the paper's eq 4).
  constexpr int kGrid = 20000;
  std::vector<double> grid_x(kGrid + 1);
  std::vector<double> grid_s(kGrid + 1, 0.0);
  for (int k = 0; k <= kGrid; ++k) grid_x[k] = 100.0 * k / kGrid;
  for (int k = 1; k <= kGrid; ++k) {
    const double f0 = std::hypot(1.0, path.dy(grid_x[k - 1]));
    const double f1 = std::hypot(1.0, path.dy(grid_x[k]));
    grid_s[k] = grid_s[k - 1] + 0.5 * (f0 + f1) * (grid_x[k] - grid_x[k - 1]);
  }
  const double length = grid_s[kGrid];
  auto x_of_s = [&](double s) {
    const auto it = std::lower_bound(grid_s.begin(), grid_s.end(), s);
    const auto k = static_cast<std::size_t>(std::clamp<std::ptrdiff_t>(it - grid_s.begin(), 1, kGrid));
    const double f = (s - grid_s[k - 1]) / (grid_s[k] - grid_s[k - 1]);
    return grid_x[k - 1] + std::clamp(f, 0.0, 1.0) * (grid_x[k] - grid_x[k - 1]);
  };

  // Trapezoidal profile (eq 3-10, with the corrected eq 6).
  const double accel_time = kMaxSpeed / kMaxAccel;
  const double cruise_end = length / kMaxSpeed;
  const double duration = cruise_end + accel_time;
  auto speed = [&](double t) {
    if (t < accel_time) return kMaxAccel * t;
    if (t < cruise_end) return kMaxSpeed;
    return std::max(0.0, kMaxAccel * (duration - t));
  };
  auto distance = [&](double t) {
    if (t < accel_time) return 0.5 * kMaxAccel * t * t;
    const double a = 0.5 * kMaxSpeed * accel_time;
    if (t < cruise_end) return a + kMaxSpeed * (t - accel_time);
    const double r = duration - t;
    return length - 0.5 * kMaxAccel * r * r;
  };

  Series t(kSamples);
  for (std::size_t i = 0; i < kSamples; ++i) t[i] = duration * static_cast<double>(i) / (kSamples - 1);

  // Leader.
  Series lx(kSamples), ly(kSamples), lth(kSamples), lv(kSamples), lw(kSamples), lk(kSamples);
  for (std::size_t i = 0; i < kSamples; ++i) {
    const double x = x_of_s(distance(t[i]));
    const double d1 = path.dy(x);
    lx[i] = x;
    ly[i] = path.y(x);
    lth[i] = std::atan2(d1, 1.0);
    lv[i] = speed(t[i]);
    lk[i] = path.ddy(x) / std::pow(1 + d1 * d1, 1.5);
    lw[i] = lv[i] * lk[i];
  }

  const double back = -kSide * std::sqrt(3.0) / 2;
  const std::vector<Robot> robots = {{"leader", 0, 0}, {"left", back, kSide / 2}, {"right", back, -kSide / 2}};

  json series = json::object();
  std::vector<Series> true_x, true_y;
  for (const Robot& robot : robots) {
    Series x(kSamples), y(kSamples), th(kSamples), v(kSamples), w(kSamples);
    for (std::size_t i = 0; i < kSamples; ++i) {
      const double c = std::cos(lth[i]);
      const double s = std::sin(lth[i]);
      const double rx = c * robot.ox - s * robot.oy;  // R(θ)·o
      const double ry = s * robot.ox + c * robot.oy;
      x[i] = lx[i] + rx;
      y[i] = ly[i] + ry;
      // Rigid-body velocity of the leader frame: ṗ_f = ṗ_L + ω·J·R(θ)·o.
      const double vx = lv[i] * c - lw[i] * ry;
      const double vy = lv[i] * s + lw[i] * rx;
      v[i] = std::hypot(vx, vy);
      // The direction of travel does not depend on the speed: take it at unit leader speed, so that it
      // is defined at rest too.
      th[i] = std::atan2(s + lk[i] * rx, c - lk[i] * ry);
    }
    // The follower's heading rate, from its unwrapped heading.
    Series unwrapped = th;
    for (std::size_t i = 1; i < kSamples; ++i) unwrapped[i] = unwrapped[i - 1] + wrap(th[i] - th[i - 1]);
    w = derivative(unwrapped, t);
    if (robot.name == "leader") w = lw;

    Series vl(kSamples), vr(kSamples);
    for (std::size_t i = 0; i < kSamples; ++i) {
      vl[i] = v[i] - w[i] * kWheelBase / 2;
      vr[i] = v[i] + w[i] * kWheelBase / 2;
    }

    // The paper's method: differences of slightly noisy positions (eq 22-25), angle by atan (eq 16).
    Series nx = x, ny = y;
    for (std::size_t i = 0; i < kSamples; ++i) {
      nx[i] += 0.004 * unit(rng);
      ny[i] += 0.004 * unit(rng);
    }
    Series vp(kSamples), thp(kSamples);
    for (std::size_t i = 1; i < kSamples; ++i) {
      const double dx = nx[i] - nx[i - 1];
      const double dy = ny[i] - ny[i - 1];
      vp[i] = std::hypot(dx, dy) / (t[i] - t[i - 1]);
      thp[i] = std::atan(dy / (std::abs(dx) > 1e-12 ? dx : 1e-12));
    }
    vp[0] = vp[1];
    thp[0] = thp[1];
    Series wp = derivative(thp, t);
    Series vlp(kSamples), vrp(kSamples);
    for (std::size_t i = 0; i < kSamples; ++i) {
      vlp[i] = vp[i] - wp[i] * kWheelBase / 2;
      vrp[i] = vp[i] + wp[i] * kWheelBase / 2;
    }

    json s = {{"t", t},        {"x_ref", x},        {"y_ref", y},          {"heading_ref", th},
              {"v_ref", v},    {"omega_ref", w},    {"v_left_ref", vl},    {"v_right_ref", vr},
              {"v_paper", vp}, {"omega_paper", wp}, {"v_left_paper", vlp}, {"v_right_paper", vrp}};

    if (run) {
      // Tracking: a slow lateral wander and a small lag; UWB estimates with 5 cm noise.
      Series ax(kSamples), ay(kSamples), ath(kSamples), av(kSamples), aw(kSamples), avl(kSamples), avr(kSamples);
      Series ex(kSamples), ey(kSamples), eth(kSamples);
      const double phase = static_cast<double>(&robot - robots.data());
      for (std::size_t i = 0; i < kSamples; ++i) {
        const double lateral = 0.12 * std::sin(0.11 * t[i] + phase) * std::min(1.0, t[i] / 10);
        ax[i] = x[i] - lateral * std::sin(th[i]);
        ay[i] = y[i] + lateral * std::cos(th[i]);
        ath[i] = wrap(th[i] + 0.02 * std::cos(0.11 * t[i] + phase));
        av[i] = v[i] * (1 - 0.03 * std::exp(-t[i])) + 0.01 * unit(rng);
        aw[i] = w[i] + 0.004 * unit(rng);
        avl[i] = av[i] - aw[i] * kWheelBase / 2;
        avr[i] = av[i] + aw[i] * kWheelBase / 2;
        ex[i] = ax[i] + 0.05 * unit(rng);
        ey[i] = ay[i] + 0.05 * unit(rng);
        eth[i] = wrap(ath[i] + 0.01 * unit(rng));
      }
      s["x"] = ax;
      s["y"] = ay;
      s["heading"] = ath;
      s["v"] = av;
      s["omega"] = aw;
      s["v_left"] = avl;
      s["v_right"] = avr;
      s["x_est"] = ex;
      s["y_est"] = ey;
      s["heading_est"] = eth;
      true_x.push_back(ax);
      true_y.push_back(ay);
    } else {
      true_x.push_back(x);
      true_y.push_back(y);
    }
    series[robot.name] = std::move(s);
  }

  json pairs = json::array();
  json pair_errors = {{"t", t}};
  const std::vector<std::pair<int, int>> pair_index = {{0, 1}, {0, 2}, {1, 2}};
  for (const auto& [a, b] : pair_index) {
    Series e(kSamples);
    for (std::size_t i = 0; i < kSamples; ++i) {
      e[i] = std::hypot(true_x[a][i] - true_x[b][i], true_y[a][i] - true_y[b][i]) - kSide;
    }
    pairs.push_back({{"a", robots[a].name}, {"b", robots[b].name}, {"desired_m", kSide}});
    pair_errors[robots[a].name + "-" + robots[b].name] = e;
  }

  // Feasibility: the first time a robot's reference wheel speed exceeds the limit.
  json plan_robots = json::array();
  for (const Robot& robot : robots) {
    json violations = json::array();
    const json& s = series[robot.name];
    for (std::size_t i = 0; i < kSamples; ++i) {
      const double wheel =
          std::max(std::abs(s["v_left_ref"][i].get<double>()), std::abs(s["v_right_ref"][i].get<double>()));
      if (wheel > kMaxWheel) {
        violations.push_back({{"kind", "wheel_speed"}, {"first_time_s", t[i]}, {"value", wheel}, {"limit", kMaxWheel}});
        break;
      }
    }
    plan_robots.push_back({{"name", robot.name},
                           {"offset", {robot.ox, robot.oy}},
                           {"max_speed_mps", 1.5 * kMaxSpeed},
                           {"max_wheel_speed_mps", kMaxWheel},
                           {"feasible", violations.empty()},
                           {"violations", violations}});
  }

  const json anchors = json::array({{-10.0, -20.0, 2.5}, {110.0, -20.0, 2.5}, {110.0, 70.0, 2.5}, {-10.0, 70.0, 2.5}});
  json data = {
      {"kind", run ? "run" : "plan"},
      {"title", run ? "formation run — fixture scenario" : "formation plan — fixture scenario"},
      {"scenario",
       {{"name", "fixture </script><!-- <script> & \"quotes\""},
        {"leader",
         {{"start", {{"x", 0}, {"y", 0}, {"heading_deg", 30}}},
          {"goal", {{"x", 100}, {"y", 40}, {"heading_deg", 80}}},
          {"max_speed_mps", kMaxSpeed},
          {"max_accel_mps2", kMaxAccel}}},
        {"formation", {{"shape", "triangle"}, {"side_m", kSide}}},
        {"path", {{"kind", "cubic"}}},
        {"robot", {{"wheel_base_m", kWheelBase}, {"max_wheel_speed_mps", kMaxWheel}}},
        {"uwb", {{"anchors", anchors}, {"range_noise_std_m", 0.05}, {"rate_hz", 10}}},
        {"simulation", {{"dt_s", 0.01}, {"seed", 1}}}}},
      {"plan",
       {{"path", {{"kind", "cubic"}, {"coefficients", {path.a0, path.a1, path.a2, path.a3}}, {"length_m", length}}},
        {"profile",
         {{"kind", "trapezoidal"},
          {"accel_time_s", accel_time},
          {"cruise_end_s", cruise_end},
          {"duration_s", duration},
          {"peak_speed_mps", kMaxSpeed}}},
        {"robots", plan_robots}}},
      {"start", {{"x", 0.0}, {"y", 0.0}, {"heading", heading1}}},
      {"goal", {{"x", 100.0}, {"y", 40.0}, {"heading", heading2}}},
      {"anchors", run ? anchors : json::array()},
      {"robots", {"leader", "left", "right"}},
      {"pairs", pairs},
      {"series", series},
      {"pair_errors", pair_errors},
  };

  if (run) {
    // Step responses: a lightly damped second order with PID (reaches the target), and an oscillating,
    // undershooting first order without (the paper's Fig. 12-15).
    constexpr std::size_t kSteps = 600;
    json step_responses = json::object();
    for (const auto& [name, unit_name, target] :
         {std::tuple{"linear", "m/s", 1.0}, std::tuple{"angular", "rad/s", 0.5}}) {
      Series st(kSteps), with(kSteps), without(kSteps);
      for (std::size_t i = 0; i < kSteps; ++i) {
        st[i] = 6.0 * static_cast<double>(i) / (kSteps - 1);
        const double zeta = 0.6;
        const double wn = 6.0;
        const double wd = wn * std::sqrt(1 - zeta * zeta);
        with[i] = target * (1 - std::exp(-zeta * wn * st[i]) *
                                    (std::cos(wd * st[i]) + zeta / std::sqrt(1 - zeta * zeta) * std::sin(wd * st[i])));
        without[i] = target * 0.9 * (1 - std::exp(-4 * st[i])) * (1 + 0.05 * std::sin(9 * st[i]));
      }
      step_responses[name] = {{"unit", unit_name},
                              {"target", target},
                              {"t", st},
                              {"with_pid", with},
                              {"without_pid", without},
                              {"metrics",
                               {{"with_pid",
                                 {{"rise_time_s", 0.3},
                                  {"overshoot_percent", 9.5},
                                  {"settling_time_s", 1.1},
                                  {"steady_state_error", 0.0004}}},
                                {"without_pid",
                                 {{"rise_time_s", 0.55},
                                  {"overshoot_percent", 0.0},
                                  {"settling_time_s", std::numeric_limits<double>::quiet_NaN()},
                                  {"steady_state_error", 0.1 * target}}}}}};
    }
    data["step_responses"] = step_responses;
    data["law"] = "kanayama";
    data["summary"] = {
        {"status", "completed"},
        {"duration_s", duration},
        {"steps", kSamples},
        {"tracking",
         {{"leader", {{"rms_m", 0.08}, {"max_m", 0.12}}},
          {"left", {{"rms_m", 0.09}, {"max_m", 0.13}}},
          {"right", {{"rms_m", 0.085}, {"max_m", 0.125}}}}},
        {"formation",
         {{"leader-left", {{"rms_m", 0.1}, {"max_m", 0.21}}},
          {"leader-right", {{"rms_m", 0.11}, {"max_m", 0.24}}},
          {"left-right", {{"rms_m", 0.05}, {"max_m", 0.09}}}}},
        {"localization",
         {{"rms_error_m", 0.071},
          {"max_error_m", 0.19},
          {"heading_rms_error_rad", std::numeric_limits<double>::quiet_NaN()}}},
    };
  }
  return data;
}

void write(const std::filesystem::path& file, const nlohmann::json& data) {
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  formation::report::write_report(file, data);
  std::cout << "wrote " << file.string() << " (" << std::filesystem::file_size(file) << " bytes, "
            << data["kind"].get<std::string>() << ")\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: " << (argc > 0 ? argv[0] : "make_report_fixture") << " RUN.html PLAN.html\n";
    return 2;
  }
  try {
    write(argv[1], make_data(true));
    write(argv[2], make_data(false));
  } catch (const std::exception& error) {
    std::cerr << "make_report_fixture: " << error.what() << "\n";
    return 1;
  }
  return 0;
}
