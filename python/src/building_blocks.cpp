#include "building_blocks.hpp"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "convert.hpp"
#include "formation/control/pursuit.hpp"
#include "formation/control/safety_filter.hpp"
#include "formation/control/tracking.hpp"
#include "formation/core/parameters.hpp"
#include "formation/core/proximity.hpp"
#include "formation/core/validation.hpp"
#include "formation/localization/uwb.hpp"
#include "formation/planning/arc_length.hpp"
#include "formation/planning/formation_shape.hpp"
#include "formation/planning/path.hpp"
#include "formation/planning/planning_params.hpp"
#include "formation/planning/velocity_profile.hpp"

namespace formation::python {
namespace {

using namespace pybind11::literals;

// The scenario file's limits (kCoordinate, kMaxWaypoints); headings within two turns.
constexpr double kMaxCoordinate = kCoordinate.max;
constexpr double kMaxHeading = 4.0 * std::numbers::pi;
// The building blocks' own arguments, as generous as the scenario keys they stand for, so that every
// product they form (v²/a, gains × errors, 1/σ²) stays finite.
constexpr Range kPathLength = positive(1e-6, 1e9);     // m: any path within the coordinates' square
constexpr Range kTagHeight = bounds(-1e4, 1e4);        // m: uwb.tag_height
constexpr Range kTrackedHeading = bounds(-1e6, 1e6);   // rad: an unwrapped heading
constexpr Range kTrackedSpeed = bounds(-1e3, 1e3);     // m/s: a reference's v
constexpr Range kTrackedTurnRate = bounds(-1e4, 1e4);  // rad/s: a reference's omega
constexpr Range kRobotSize = positive(1e-3, 100.0);    // m: robot.radius, robot.wheel_base

/// Throws std::invalid_argument (ValueError) "name: why" when `value` is outside `range`.
void require_range(double value, const Range& range, const std::string& name, std::string_view unit) {
  if (const std::string refusal = range.refusal(value, unit); !refusal.empty())
    throw std::invalid_argument(name + ": " + refusal);
}

/// Every value of `values` within `range` (the first one outside named by its index).
void require_all(const DoubleArray& values, const Range& range, const std::string& name, std::string_view unit) {
  const double* data = values.data();
  for (py::ssize_t i = 0; i < values.size(); ++i) {
    if (const std::string refusal = range.refusal(data[i], unit); !refusal.empty()) {
      throw std::invalid_argument(name + (values.ndim() == 0 ? "" : "[" + std::to_string(i) + "]") + ": " + refusal);
    }
  }
}

void require_in(double value, double limit, const std::string& name) {
  if (!std::isfinite(value) || std::abs(value) > limit) {
    throw std::invalid_argument(name + ": " + std::to_string(value) + " is not a finite number within ±" +
                                std::to_string(limit));
  }
}

Pose2 pose(const std::vector<double>& values, const std::string& name) {
  if (values.size() != 3)
    throw std::invalid_argument(name + ": expected (x, y, heading), got " + std::to_string(values.size()) + " values");
  require_in(values[0], kMaxCoordinate, name + " x (m)");
  require_in(values[1], kMaxCoordinate, name + " y (m)");
  require_in(values[2], kMaxHeading, name + " heading (rad)");
  return {values[0], values[1], values[2]};
}

template <typename T>
T enum_value(const std::string& text, std::span<const EnumName<T>> names, const std::string& key) {
  for (const auto& entry : names) {
    if (entry.name == text) return entry.value;
  }
  throw ScenarioRefusal(key + ": unknown value '" + text + "'", key);
}

/// A path with its arc-length table: what the planner builds for the leader.
class PyPath {
 public:
  explicit PyPath(Path path) : arc_(std::move(path)) {}

  [[nodiscard]] const ArcLengthTable& arc() const noexcept { return arc_; }

  /// Position, dp/du, heading, curvature and dκ/ds at global parameters u (clamped to the path).
  [[nodiscard]] py::dict evaluate(const py::object& u_values) const {
    const auto u = finite_vector(u_values, "u");
    return points(u, false);
  }

  [[nodiscard]] py::dict at_arc_length(const py::object& s_values) const {
    const auto s = finite_vector(s_values, "s");
    return points(s, true);
  }

  [[nodiscard]] py::array_t<double> arc_length(const py::object& u_values) const {
    const auto u = finite_vector(u_values, "u");
    return map(u, [this](double value) { return arc_.arc_length_at(value); });
  }

  [[nodiscard]] py::array_t<double> parameter_at(const py::object& s_values) const {
    const auto s = finite_vector(s_values, "s");
    return map(s, [this](double value) { return arc_.parameter_at(value); });
  }

  template <typename F>
  static py::array_t<double> map(const DoubleArray& in, F f) {
    const std::size_t size = static_cast<std::size_t>(in.size());
    py::array_t<double> out = new_vector(size);
    double* result = out.mutable_data();
    const double* values = in.data();
    {
      py::gil_scoped_release release;
      for (std::size_t i = 0; i < size; ++i) result[i] = f(values[i]);
    }
    return out;
  }

 private:
  [[nodiscard]] py::dict points(const DoubleArray& in, bool by_arc_length) const {
    const std::size_t size = static_cast<std::size_t>(in.size());
    const NamedColumns out({"u", "x", "y", "dx", "dy", "heading", "curvature", "curvature_rate"}, size);
    const double* values = in.data();
    {
      py::gil_scoped_release release;
      for (std::size_t i = 0; i < size; ++i) {
        const double u =
            by_arc_length ? arc_.parameter_at(values[i]) : std::clamp(values[i], 0.0, arc_.path().parameter_end());
        const PathPoint point = arc_.path().evaluate(u);
        const double row[] = {u,
                              point.position.x(),
                              point.position.y(),
                              point.d1.x(),
                              point.d1.y(),
                              point.heading(),
                              point.curvature(),
                              point.curvature_rate()};
        for (std::size_t k = 0; k < std::size(row); ++k) out.column(k)[i] = row[k];
      }
    }
    return out.dict();
  }

  ArcLengthTable arc_;
};

std::vector<Waypoint> waypoints(const std::vector<std::vector<double>>& via) {
  if (via.size() > kMaxWaypoints) {
    throw std::invalid_argument("via: " + std::to_string(via.size()) + " waypoints is more than the limit of " +
                                std::to_string(kMaxWaypoints));
  }
  std::vector<Waypoint> points;
  for (std::size_t i = 0; i < via.size(); ++i) {
    const std::vector<double>& values = via[i];
    const std::string name = "via[" + std::to_string(i) + "]";
    if (values.size() != 2 && values.size() != 3) {
      throw std::invalid_argument(name + ": expected (x, y) or (x, y, heading), got " + std::to_string(values.size()) +
                                  " values");
    }
    require_in(values[0], kMaxCoordinate, name + " x (m)");
    require_in(values[1], kMaxCoordinate, name + " y (m)");
    if (values.size() == 3) require_in(values[2], kMaxHeading, name + " heading (rad)");
    Waypoint point{values[0], values[1], std::nullopt};
    if (values.size() == 3) point.heading = values[2];
    points.push_back(point);
  }
  return points;
}

// Anchors as an (N, 3) array of positions.
std::vector<Eigen::Vector3d> anchors_of(const py::object& anchors_values) {
  const auto anchors = numeric_array(anchors_values, "anchors");
  if (anchors.ndim() != 2 || anchors.shape(1) != 3) throw std::invalid_argument("anchors: expected an (N, 3) array");
  if (anchors.shape(0) > 64)
    throw std::invalid_argument("anchors: " + std::to_string(anchors.shape(0)) +
                                " anchors is more than the limit of 64");
  std::vector<Eigen::Vector3d> result;
  for (py::ssize_t i = 0; i < anchors.shape(0); ++i) {
    const Eigen::Vector3d anchor(anchors.at(i, 0), anchors.at(i, 1), anchors.at(i, 2));
    for (int axis = 0; axis < 3; ++axis) {
      require_range(anchor[axis], kCoordinate, "anchors[" + std::to_string(i) + "][" + std::to_string(axis) + "]", "m");
    }
    result.push_back(anchor);
  }
  return result;
}

// Ranges as a C-contiguous (N,) or (M, N) array, N = the anchors; NaN marks a missing range.
DoubleArray ranges_of(const py::object& ranges_values, std::size_t anchors) {
  auto ranges = numeric_array(ranges_values, "ranges");
  if ((ranges.ndim() != 1 && ranges.ndim() != 2) ||
      ranges.shape(ranges.ndim() - 1) != static_cast<py::ssize_t>(anchors)) {
    throw std::invalid_argument("ranges: expected an array of shape (N,) or (M, N), N = " + std::to_string(anchors) +
                                " anchors");
  }
  const std::size_t rounds = ranges.ndim() == 1 ? 1 : static_cast<std::size_t>(ranges.shape(0));
  if (rounds * anchors > kMaxArrayElements)
    throw std::invalid_argument("ranges: more than the limit of " + std::to_string(kMaxArrayElements) + " values");
  // NaN marks a missing range; a range is a distance within the coordinates' reach.
  const double* data = ranges.data();
  for (std::size_t i = 0; i < rounds * anchors; ++i) {
    if (!std::isnan(data[i]) && !(data[i] >= 0.0 && data[i] <= 1e7)) {
      throw std::invalid_argument("ranges: " + format_value(data[i]) +
                                  " is not NaN (no range) or a range in [0, 1e7] m");
    }
  }
  return ranges;
}

// One fix per round of ranges, in arrays allocated with the GIL held and filled without it.
struct UwbFixes {
  explicit UwbFixes(std::size_t rounds)
      : x(new_vector(rounds)),
        y(new_vector(rounds)),
        covariance({static_cast<py::ssize_t>(rounds), py::ssize_t{2}, py::ssize_t{2}}),
        status(rounds),
        used(static_cast<py::ssize_t>(rounds)),
        rejected(static_cast<py::ssize_t>(rounds)) {}

  void compute(std::span<const Eigen::Vector3d> anchors, const double* ranges, double tag_height,
               double range_noise_std, const UwbEstimatorOptions& options) {
    double* xs = x.mutable_data();
    double* ys = y.mutable_data();
    double* cov = covariance.mutable_data();
    std::int64_t* used_out = used.mutable_data();
    std::int64_t* rejected_out = rejected.mutable_data();
    py::gil_scoped_release release;
    std::vector<RangeMeasurement> round;
    for (std::size_t m = 0; m < status.size(); ++m) {
      round.clear();
      for (std::size_t a = 0; a < anchors.size(); ++a) {
        const double range = ranges[m * anchors.size() + a];
        if (!std::isnan(range)) round.push_back({a, range});
      }
      const UwbFix fix = estimate_position(anchors, round, tag_height, range_noise_std, options);
      xs[m] = fix.position.x();
      ys[m] = fix.position.y();
      for (int i = 0; i < 4; ++i) cov[m * 4 + static_cast<std::size_t>(i)] = fix.covariance(i / 2, i % 2);
      status[m] = fix.status;
      used_out[m] = static_cast<std::int64_t>(fix.ranges_used);
      rejected_out[m] = static_cast<std::int64_t>(fix.rejected);
    }
  }

  // Python's values: floats, a 2×2 array and str for a single round; arrays and a list of str otherwise.
  [[nodiscard]] py::dict to_python(bool single) const {
    py::list names;
    for (UwbStatus s : status) names.append(to_string(s));
    py::dict result;
    if (single) {
      result["x"] = py::float_(x.at(0));
      result["y"] = py::float_(y.at(0));
      result["covariance"] = covariance[py::int_(0)];
      result["status"] = names[0];
      result["ranges_used"] = py::int_(used.at(0));
      result["rejected"] = py::int_(rejected.at(0));
    } else {
      result["x"] = x;
      result["y"] = y;
      result["covariance"] = covariance;
      result["status"] = names;
      result["ranges_used"] = used;
      result["rejected"] = rejected;
    }
    return result;
  }

  py::array_t<double> x;
  py::array_t<double> y;
  py::array_t<double> covariance;
  std::vector<UwbStatus> status;
  py::array_t<std::int64_t> used;
  py::array_t<std::int64_t> rejected;
};

py::dict uwb_fix(const py::object& anchors_values, const py::object& ranges_values, double tag_height,
                 double range_noise_std, bool reject_outliers) {
  const std::vector<Eigen::Vector3d> anchors = anchors_of(anchors_values);
  require_range(tag_height, kTagHeight, "tag_height", "m");
  require_range(range_noise_std, kStdDev, "range_noise_std", "m");
  const auto ranges = ranges_of(ranges_values, anchors.size());
  const bool single = ranges.ndim() == 1;
  UwbFixes fixes(single ? 1 : static_cast<std::size_t>(ranges.shape(0)));
  UwbEstimatorOptions options;
  options.reject_outliers = reject_outliers;
  fixes.compute(anchors, ranges.data(), tag_height, range_noise_std, options);
  return fixes.to_python(single);
}

py::array_t<double> crb(const py::object& anchors_values, const py::object& xy_values, double tag_height,
                        double range_noise_std) {
  const std::vector<Eigen::Vector3d> anchors = anchors_of(anchors_values);
  require_range(tag_height, kTagHeight, "tag_height", "m");
  require_range(range_noise_std, kStdDev, "range_noise_std", "m");
  auto xy = numeric_array(xy_values, "xy");
  if ((xy.ndim() != 1 && xy.ndim() != 2) || xy.shape(xy.ndim() - 1) != 2)
    throw std::invalid_argument("xy: expected an array of shape (2,) or (M, 2)");
  const bool single = xy.ndim() == 1;
  const std::size_t points = single ? 1 : static_cast<std::size_t>(xy.shape(0));
  if (points > kMaxArrayElements)
    throw std::invalid_argument("xy: more than the limit of " + std::to_string(kMaxArrayElements) + " points");
  const double* in = xy.data();
  for (std::size_t i = 0; i < 2 * points; ++i) require_range(in[i], kCoordinate, "xy", "m");
  py::array_t<double> out({static_cast<py::ssize_t>(points), py::ssize_t{2}, py::ssize_t{2}});
  double* result = out.mutable_data();
  std::optional<std::size_t> unbounded;
  {
    py::gil_scoped_release release;
    for (std::size_t m = 0; m < points && !unbounded; ++m) {
      const Eigen::Matrix2d bound = position_crb(anchors, {in[2 * m], in[2 * m + 1]}, tag_height, range_noise_std);
      if (!bound.allFinite()) unbounded = m;
      for (int i = 0; i < 4; ++i) result[m * 4 + static_cast<std::size_t>(i)] = bound(i / 2, i % 2);
    }
  }
  // Fewer than two anchors in independent directions: no finite bound, and no fix either.
  if (unbounded) {
    throw std::invalid_argument("xy" + (single ? std::string() : "[" + std::to_string(*unbounded) + "]") +
                                ": the anchors do not fix a position there (their directions from it do not span "
                                "the plane): the bound is infinite");
  }
  if (single) return out[py::int_(0)].cast<py::array_t<double>>();
  return out;
}

py::dict kanayama(const py::dict& reference, const py::object& x_values, const py::object& y_values,
                  const py::object& heading_values, double k_x, double k_y, double k_theta) {
  const TrackingGains gains{k_x, k_y, k_theta};
  gains.validate("");
  const auto field = [&](const char* name) {
    if (!reference.contains(name))
      throw py::key_error(std::string("reference: no '") + name + "' (give x, y, heading, v, omega)");
    return finite_vector(reference[name], std::string("reference['") + name + "']");
  };
  const auto checked = [](DoubleArray values, const Range& range, const std::string& name, std::string_view unit) {
    require_all(values, range, name, unit);
    return values;
  };
  const auto xr = checked(field("x"), kCoordinate, "reference['x']", "m");
  const auto yr = checked(field("y"), kCoordinate, "reference['y']", "m");
  const auto hr = checked(field("heading"), kTrackedHeading, "reference['heading']", "rad");
  const auto vr = checked(field("v"), kTrackedSpeed, "reference['v']", "m/s");
  const auto wr = checked(field("omega"), kTrackedTurnRate, "reference['omega']", "rad/s");
  const auto x = checked(finite_vector(x_values, "x"), kCoordinate, "x", "m");
  const auto y = checked(finite_vector(y_values, "y"), kCoordinate, "y", "m");
  const auto heading = checked(finite_vector(heading_values, "heading"), kTrackedHeading, "heading", "rad");
  const py::ssize_t size = xr.size();
  for (const auto* array : {&yr, &hr, &vr, &wr, &x, &y, &heading}) {
    if (array->size() != size)
      throw std::invalid_argument("kanayama: the reference and the estimate must have the same length");
  }
  py::array_t<double> v = new_vector(static_cast<std::size_t>(size));
  py::array_t<double> omega = new_vector(static_cast<std::size_t>(size));
  {
    double* v_out = v.mutable_data();
    double* omega_out = omega.mutable_data();
    const double *xr_in = xr.data(), *yr_in = yr.data(), *hr_in = hr.data(), *vr_in = vr.data(), *wr_in = wr.data();
    const double *x_in = x.data(), *y_in = y.data(), *h_in = heading.data();
    py::gil_scoped_release release;
    for (py::ssize_t i = 0; i < size; ++i) {
      ReferenceState state;
      state.x = xr_in[i];
      state.y = yr_in[i];
      state.heading = hr_in[i];
      state.v = vr_in[i];
      state.omega = wr_in[i];
      const VelocityCommand command = kanayama_control(state, {x_in[i], y_in[i], h_in[i]}, gains);
      v_out[i] = command.v;
      omega_out[i] = command.omega;
    }
  }
  py::dict result;
  result["v"] = v;
  result["omega"] = omega;
  return result;
}

py::array_t<double> pure_pursuit_curvature(const py::object& x_values, const py::object& y_values) {
  const auto x = finite_vector(x_values, "x");
  const auto y = finite_vector(y_values, "y");
  if (x.size() != y.size()) throw std::invalid_argument("pure_pursuit_curvature: x and y must have the same length");
  py::array_t<double> out = new_vector(static_cast<std::size_t>(x.size()));
  double* result = out.mutable_data();
  const double *x_in = x.data(), *y_in = y.data();
  py::gil_scoped_release release;
  for (py::ssize_t i = 0; i < x.size(); ++i) result[i] = pursuit_curvature({x_in[i], y_in[i]});
  return out;
}

// The control.pursuit keys given in `params` over their defaults, validated as a scenario's.
/// A parameter struct's keys given as a dict over their defaults; an unknown key is refused with its name.
template <typename P>
P params_of(const py::dict& params, const std::string& prefix) {
  P p;
  std::size_t used = 0;
  for (const Key<P>& key : P::keys()) {
    if (!params.contains(key.name)) continue;
    ++used;
    const py::handle value = params[py::str(key.name)];
    if (key.kind == KeyKind::choice) {
      key.set_choice(p, value.cast<bool>() ? 1 : 0);
    } else {
      key.real(p) = value.cast<double>();
    }
  }
  if (used != params.size()) {
    for (const auto& item : params) {
      const std::string name = item.first.cast<std::string>();
      const auto& keys = P::keys();
      if (std::none_of(keys.begin(), keys.end(), [&](const auto& k) { return k.name == name; }))
        throw ScenarioRefusal(prefix + "." + name + ": unknown key", prefix + "." + name);
    }
  }
  p.validate(prefix);
  return p;
}

PursuitParams pursuit_params(const py::dict& params) { return params_of<PursuitParams>(params, "control.pursuit"); }

/// The robots' safety filters at one instant: robot i's nominal command (v[i], omega[i]) filtered against
/// every other robot within safety.sensing_radius (the nearest kMaxSafetyNeighbors, keep_nearest), each
/// taken at its pose, its own nominal command and its σ, as a robot hears them on the UWB rate.
py::dict safety_filter(const py::object& x_values, const py::object& y_values, const py::object& heading_values,
                       const py::object& v_values, const py::object& omega_values, const py::object& std_values,
                       double radius, double wheel_base, double max_wheel_speed, const py::dict& params) {
  const SafetyParams safety = params_of<SafetyParams>(params, "safety");
  require_range(radius, kRobotSize, "radius", "m");
  require_range(wheel_base, kRobotSize, "wheel_base", "m");
  require_range(max_wheel_speed, kSpeed, "max_wheel_speed", "m/s");
  const auto checked = [](const py::object& values, const Range& range, const std::string& name,
                          std::string_view unit) {
    DoubleArray array = finite_vector(values, name);
    require_all(array, range, name, unit);
    return array;
  };
  const auto x = checked(x_values, kCoordinate, "x", "m");
  const auto y = checked(y_values, kCoordinate, "y", "m");
  const auto heading = checked(heading_values, kTrackedHeading, "heading", "rad");
  const auto v = checked(v_values, kTrackedSpeed, "v", "m/s");
  const auto omega = checked(omega_values, kTrackedTurnRate, "omega", "rad/s");
  const py::ssize_t size = x.size();
  DoubleArray given_sigma = std_values.is_none() ? DoubleArray(size) : checked(std_values, kNoise, "position_std", "m");
  if (std_values.is_none()) std::fill_n(given_sigma.mutable_data(), size, 0.0);
  const DoubleArray& sigma = given_sigma;
  for (const DoubleArray* array : {&y, &heading, &v, &omega, &sigma}) {
    if (array->size() != size)
      throw std::invalid_argument("safety_filter: x, y, heading, v, omega and position_std must have the same length");
  }
  const auto n = static_cast<std::size_t>(size);
  py::array_t<double> v_out = new_vector(n);
  py::array_t<double> omega_out = new_vector(n);
  py::array_t<std::int64_t> action_out(static_cast<py::ssize_t>(n));
  py::array_t<std::int64_t> heard_out(static_cast<py::ssize_t>(n));
  {
    const double *xi = x.data(), *yi = y.data(), *hi = heading.data(), *vi = v.data(), *wi = omega.data();
    const double* si = sigma.data();
    double* v_res = v_out.mutable_data();
    double* w_res = omega_out.mutable_data();
    std::int64_t* a_res = action_out.mutable_data();
    std::int64_t* h_res = heard_out.mutable_data();
    py::gil_scoped_release release;
    std::vector<NeighborState> states(n);
    std::vector<Eigen::Vector2d> where(n);
    for (std::size_t i = 0; i < n; ++i) {
      states[i] = {0.0, {xi[i], yi[i], hi[i]}, vi[i], wi[i], si[i]};
      where[i] = {xi[i], yi[i]};
    }
    std::vector<std::vector<HeardFrom>> near(n);
    for (const PointPair& pair : pairs_within(where, safety.sensing_radius)) {
      near[pair.a].push_back({pair.b, pair.distance});
      near[pair.b].push_back({pair.a, pair.distance});
    }
    std::vector<NeighborState> neighbors;
    for (std::size_t i = 0; i < n; ++i) {
      keep_nearest(near[i], safety.sensing_radius);
      neighbors.clear();
      for (const HeardFrom& heard : near[i]) neighbors.push_back(states[heard.id]);
      const SafetySelf self{states[i].pose, si[i], radius, wheel_base, max_wheel_speed};
      const SafetyOutcome out = safety_filter(self, {vi[i], wi[i]}, neighbors, safety);
      v_res[i] = out.command.v;
      w_res[i] = out.command.omega;
      a_res[i] = static_cast<std::int64_t>(out.action);
      h_res[i] = static_cast<std::int64_t>(neighbors.size());
    }
  }
  py::list actions;
  for (py::ssize_t i = 0; i < size; ++i)
    actions.append(enum_name<SafetyAction>(kSafetyActionNames, static_cast<SafetyAction>(action_out.at(i))));
  py::dict result;
  result["v"] = v_out;
  result["omega"] = omega_out;
  result["status"] = actions;
  result["neighbors"] = heard_out;
  return result;
}

py::dict pursuit(const std::string& law_name, const py::object& path_values, double x, double y, double heading,
                 std::size_t now, double reference_speed, double speed, bool ends_at_goal, bool reference_ended,
                 const py::dict& params) {
  const TrackingLaw law = enum_value<TrackingLaw>(law_name, kTrackingLawNames, "control.law");
  if (law == TrackingLaw::kanayama)
    throw std::invalid_argument("pursuit: law must be pure_pursuit or regulated_pure_pursuit");
  const auto points = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(path_values);
  if (!points || points.ndim() != 2 || points.shape(1) != 2 || points.shape(0) < 1)
    throw std::invalid_argument("path: expected an (N, 2) array of at least one point");
  if (static_cast<std::size_t>(points.shape(0)) > kMaxArrayElements)
    throw std::invalid_argument("path: more than " + std::to_string(kMaxArrayElements) + " points");
  std::vector<Eigen::Vector2d> path;
  for (py::ssize_t i = 0; i < points.shape(0); ++i) {
    path.emplace_back(points.at(i, 0), points.at(i, 1));
    if (!path.back().allFinite()) throw std::invalid_argument("path[" + std::to_string(i) + "]: not finite");
  }
  if (now >= path.size()) throw std::invalid_argument("now: " + std::to_string(now) + " is not an index of path");
  const Pose2 at = pose({x, y, heading}, "pose");
  require_in(reference_speed, kSpeed.max, "reference_speed (m/s)");
  require_in(speed, kSpeed.max, "speed (m/s)");
  PursuitInput input;
  input.path = path;
  input.now = now;
  input.reference_speed = reference_speed;
  input.speed = speed;
  input.ends_at_goal = ends_at_goal;
  input.reference_ended = reference_ended;
  const PursuitOutput out = pursuit_control(law, pursuit_params(params), at, input);
  py::dict result;
  result["v"] = out.command.v;
  result["omega"] = out.command.omega;
  result["lookahead"] = py::make_tuple(out.lookahead.x(), out.lookahead.y());
  result["along_error"] = out.along_error;
  result["rotating"] = out.rotating;
  return result;
}

py::list offsets(const std::string& shape, double side, double spacing, int count, int columns,
                 const std::vector<py::dict>& followers) {
  FormationParams params;
  params.shape = [&] {
    for (const auto& entry : kFormationShapeNames) {
      if (entry.name == shape) return entry.value;
    }
    throw ScenarioRefusal("formation.shape: unknown shape '" + shape + "'", "formation.shape");
  }();
  params.side = side;
  params.spacing = spacing;
  params.count = count;
  params.columns = columns;
  for (std::size_t i = 0; i < followers.size(); ++i) {
    const py::dict& item = followers[i];
    const std::string where = "followers[" + std::to_string(i) + "]";
    const auto value = [&](const char* key) -> py::object {
      if (!item.contains(key))
        throw py::key_error(where + ": no '" + key + "' (give name, x, y and optionally parent)");
      return item[key];
    };
    const auto text = [&](const char* key) {
      const py::object field = value(key);
      if (!py::isinstance<py::str>(field))
        throw py::type_error(where + "['" + key + "']: expected a str, not " +
                             py::str(field.get_type().attr("__name__")).cast<std::string>());
      return field.cast<std::string>();
    };
    const auto number = [&](const char* key) {
      const py::object field = value(key);
      // A Python or NumPy real number: not a bool, an array, a str or a complex.
      const bool scalar =
          !PyBool_Check(field.ptr()) && !py::isinstance<py::array>(field) &&
          (PyFloat_Check(field.ptr()) || PyLong_Check(field.ptr()) ||
           (py::hasattr(field, "dtype") &&
            std::string("fiu").find(field.attr("dtype").attr("kind").cast<std::string>()) != std::string::npos));
      if (!scalar) {
        throw py::type_error(where + "['" + key + "']: expected a number, not " +
                             py::str(field.get_type().attr("__name__")).cast<std::string>());
      }
      const double number = PyFloat_AsDouble(field.ptr());
      if (number == -1.0 && PyErr_Occurred() != nullptr) {
        PyErr_Clear();
        throw std::invalid_argument(where + "['" + key + "']: beyond the range of a float");
      }
      return number;
    };
    FollowerSpec spec;
    spec.name = text("name");
    spec.offset = {number("x"), number("y")};
    if (item.contains("parent")) spec.parent = text("parent");
    params.followers.push_back(spec);
  }
  params.validate();
  py::list result;
  for (const FollowerSpec& spec : formation_followers(params)) {
    py::dict item;
    item["name"] = spec.name;
    item["parent"] = spec.parent;
    item["x"] = spec.offset.x();
    item["y"] = spec.offset.y();
    result.append(item);
  }
  return result;
}

}  // namespace

void add_building_blocks(py::module_& module) {
  py::class_<PyPath>(module, "Path", "A leader path: polynomial segments and their arc-length table.")
      .def_property_readonly("kind", [](const PyPath& p) { return to_string(p.arc().path().kind()); })
      .def_property_readonly(
          "length", [](const PyPath& p) { return p.arc().length(); }, "m, S_max of eq (4).")
      .def_property_readonly("parameter_end", [](const PyPath& p) { return p.arc().path().parameter_end(); })
      .def_property_readonly("cubic_coefficients", [](const PyPath& p) { return p.arc().path().cubic_coefficients(); })
      .def("evaluate", &PyPath::evaluate, "u"_a)
      .def("at_arc_length", &PyPath::at_arc_length, "s"_a)
      .def("arc_length", &PyPath::arc_length, "u"_a)
      .def("parameter_at", &PyPath::parameter_at, "s"_a);
  module.def(
      "cubic_path",
      [](const std::vector<double>& start, const std::vector<double>& goal) {
        return PyPath(make_cubic_path(pose(start, "start"), pose(goal, "goal")));
      },
      "start"_a, "goal"_a);
  module.def(
      "route",
      [](const std::string& kind, const std::vector<double>& start, const std::vector<double>& goal,
         const std::vector<std::vector<double>>& via) {
        const PathKind path_kind = enum_value<PathKind>(kind, kPathKindNames, "kind");
        if (path_kind == PathKind::cubic)
          throw ScenarioRefusal("kind: a route is hermite or quintic; use cubic_path for the cubic", "kind");
        return PyPath(make_route(path_kind, pose(start, "start"), waypoints(via), pose(goal, "goal")));
      },
      "kind"_a, "start"_a, "goal"_a, "via"_a);

  py::class_<MotionProfile>(module, "VelocityProfile", "The leader's speed along its path over time.")
      .def_property_readonly("kind", [](const MotionProfile& p) { return to_string(p.kind()); })
      .def_property_readonly("length", &MotionProfile::length)
      .def_property_readonly("duration", &MotionProfile::duration)
      .def_property_readonly("accel_time", &MotionProfile::accel_time)
      .def_property_readonly("cruise_end", &MotionProfile::cruise_end)
      .def_property_readonly("peak_speed", &MotionProfile::peak_speed)
      .def(
          "at",
          [](const MotionProfile& p, const py::object& t_values) {
            const auto t = finite_vector(t_values, "t");
            const std::size_t size = static_cast<std::size_t>(t.size());
            py::array_t<double> s = new_vector(size), v = new_vector(size), a = new_vector(size);
            double *s_out = s.mutable_data(), *v_out = v.mutable_data(), *a_out = a.mutable_data();
            const double* in = t.data();
            {
              py::gil_scoped_release release;
              for (std::size_t i = 0; i < size; ++i) {
                const ProfileSample sample = p.at(in[i]);
                s_out[i] = sample.s;
                v_out[i] = sample.v;
                a_out[i] = sample.a;
              }
            }
            py::dict result;
            result["s"] = s;
            result["v"] = v;
            result["a"] = a;
            return result;
          },
          "t"_a)
      .def(
          "time_at",
          [](const MotionProfile& p, const py::object& s_values) {
            return PyPath::map(finite_vector(s_values, "s"), [&p](double s) { return p.time_at(s); });
          },
          "s"_a);
  module.def(
      "velocity_profile",
      [](double length, double max_speed, double max_accel) {
        require_range(length, kPathLength, "length", "m");
        require_range(max_speed, kSpeed, "max_speed", "m/s");
        require_range(max_accel, kAccel, "max_accel", "m/s^2");
        return MotionProfile::trapezoidal(length, max_speed, max_accel);
      },
      "length"_a, "max_speed"_a, "max_accel"_a);
  module.def("formation_offsets", &offsets, "shape"_a, "side"_a, "spacing"_a, "count"_a, "columns"_a, "followers"_a);
  module.def("uwb_fix", &uwb_fix, "anchors"_a, "ranges"_a, "tag_height"_a, "range_noise_std"_a,
             py::arg("reject_outliers").noconvert());
  module.def("position_crb", &crb, "anchors"_a, "xy"_a, "tag_height"_a, "range_noise_std"_a);
  module.def("kanayama", &kanayama, "reference"_a, "x"_a, "y"_a, "heading"_a, "k_x"_a, "k_y"_a, "k_theta"_a);
  module.def("pure_pursuit_curvature", &pure_pursuit_curvature, "x"_a, "y"_a);
  module.def("safety_filter", &safety_filter, "x"_a, "y"_a, "heading"_a, "v"_a, "omega"_a, "position_std"_a,
             "radius"_a, "wheel_base"_a, "max_wheel_speed"_a, "params"_a);
  module.def("pursuit", &pursuit, "law"_a, "path"_a, "x"_a, "y"_a, "heading"_a, "now"_a, "reference_speed"_a, "speed"_a,
             "ends_at_goal"_a, "reference_ended"_a, "params"_a);
}

}  // namespace formation::python
