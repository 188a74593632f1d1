// The Python module `formation._core`: the scenario, the plan as a function of time, the streaming
// simulator and the result files of the `formation` command, through the same library calls. The public
// API and its documentation are in formation/__init__.py and __init__.pyi.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "building_blocks.hpp"
#include "convert.hpp"
#include "formation/core/validation.hpp"
#include "formation/io/localize_files.hpp"
#include "formation/io/recording_log.hpp"
#include "formation/io/plan_output.hpp"
#include "formation/io/run_files.hpp"
#include "formation/io/run_output.hpp"
#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"
#include "formation/report/report.hpp"
#include "formation/report/report_data.hpp"
#include "formation/report/run_session.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/scenario.hpp"
#include "formation/sim/simulator.hpp"

namespace formation::python {
namespace {

using namespace pybind11::literals;

// The name a dict's errors carry before they are stripped: a dict has keys, not lines.
constexpr const char* kDictSource = "scenario";

/// A scenario file's contents and where they came from: its file, or none for a dict or the default.
struct ScenarioSource {
  io::ScenarioFile contents;
  std::filesystem::path file;
  std::string title;  ///< as the command's titles name it
};

// The library's refusal as Python's: a file's keeps its file:line, a dict's is the key and the message.
ScenarioRefusal refusal(const ParameterError& error, const ScenarioSource& source) {
  if (source.file.empty()) return {error.what(), error.field()};
  const io::ScenarioError located = io::locate_error(error, source.file);
  return {located.what(), error.field()};
}

ScenarioSource source_from_text(const std::string& text) {
  try {
    return {io::parse_scenario_file(text, kDictSource), {}, "scenario from Python"};
  } catch (const io::ScenarioError& error) {
    std::string prefix = std::string(kDictSource) + (error.line() > 0 ? ":" + std::to_string(error.line()) : "") + ": ";
    std::string message = error.what();
    if (message.rfind(prefix, 0) == 0) message.erase(0, prefix.size());
    throw ScenarioRefusal(message, error.key());
  }
}

ScenarioSource source_from_file(const std::filesystem::path& file) {
  try {
    return {io::load_scenario_file(file), file, file.filename().string()};
  } catch (const io::ScenarioError& error) {
    throw ScenarioRefusal(error.what(), error.key());
  }
}

ScenarioSource source_default() { return {io::ScenarioFile{}, {}, "default scenario"}; }

std::string title(const char* command, const std::string& name) {
  return std::string("formation ") + command + " — " + name;
}

// A Python callable called with fractions while the GIL is released; it takes the GIL for each call.
std::function<void(double)> progress_callback(const py::object& progress) {
  if (progress.is_none()) return {};
  if (!PyCallable_Check(progress.ptr())) throw py::type_error("progress: expected a callable or None");
  return [progress](double fraction) {
    py::gil_scoped_acquire gil;
    progress(fraction);
  };
}

/// The header and the columns of a result CSV written by the library (no quoted fields: robot names and
/// statuses are tokens). Throws std::runtime_error for a row that does not fit the header.
template <typename IsText>
void parse_csv(const std::string& csv, const IsText& is_text, std::vector<std::string>& names,
               std::vector<std::vector<double>>& numbers, std::vector<std::vector<std::string>>& texts) {
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  {
    std::istringstream header(line);
    std::string name;
    while (std::getline(header, name, ',')) names.push_back(name);
  }
  numbers.resize(names.size());
  texts.resize(names.size());
  std::size_t row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (static_cast<std::size_t>(std::count(line.begin(), line.end(), ',')) + 1 != names.size()) {
      throw std::runtime_error("CSV row " + std::to_string(row) + " does not have the header's " +
                               std::to_string(names.size()) + " fields");
    }
    std::size_t start = 0;
    for (std::size_t column = 0; column < names.size(); ++column) {
      const std::size_t end = std::min(line.find(',', start), line.size());
      const std::string_view field(line.data() + start, end - start);
      if (is_text(names[column])) {
        texts[column].emplace_back(field);
      } else {
        double value = 0.0;
        const auto [next, error] = std::from_chars(field.data(), field.data() + field.size(), value);
        if (error != std::errc() || next != field.data() + field.size()) {
          throw std::runtime_error("cannot read back the number '" + std::string(field) + "' of column " +
                                   names[column]);
        }
        numbers[column].push_back(value);
      }
      start = end + 1;
    }
  }
}

/// Columns of a result CSV as NumPy arrays: text columns (robot, status) as str arrays, the others float64,
/// parsed back exactly (the writer prints the shortest text that reads back to the same double).
py::dict csv_columns(const std::string& csv) {
  std::vector<std::string> names;
  std::vector<std::vector<double>> numbers;
  std::vector<std::vector<std::string>> texts;
  const auto is_text = [](const std::string& name) { return name == "robot" || name == "status"; };
  {
    py::gil_scoped_release release;
    parse_csv(csv, is_text, names, numbers, texts);
  }
  py::dict columns;
  const py::object numpy_array = py::module_::import("numpy").attr("array");
  for (std::size_t column = 0; column < names.size(); ++column) {
    if (is_text(names[column])) {
      columns[py::str(names[column])] = numpy_array(py::cast(texts[column]), "dtype"_a = "str");
    } else {
      auto* owned = new std::vector<double>(std::move(numbers[column]));
      const py::capsule free_when_done(owned, [](void* data) { delete static_cast<std::vector<double>*>(data); });
      columns[py::str(names[column])] =
          py::array_t<double>(static_cast<py::ssize_t>(owned->size()), owned->data(), free_when_done);
    }
  }
  return columns;
}

/// Refuses, before a table's text is parsed, a table whose columns would hold more than kMaxArrayElements
/// values each: the rows `rows` selects of `samples` samples of `robots` robots.
void require_table_rows(const io::RowSelection& rows, std::size_t samples, std::size_t robots) {
  std::size_t selected = 0;
  for (std::size_t r = 0; r < robots; ++r) selected += rows.has_robot(r) ? 1 : 0;
  const std::size_t kept = samples == 0 ? 0 : (samples - 1) / rows.stride + 1 + ((samples - 1) % rows.stride != 0);
  const double values = static_cast<double>(kept) * static_cast<double>(selected);
  if (values > static_cast<double>(kMaxArrayElements)) {
    throw std::invalid_argument(
        "output.rate: the table would hold " + format_value(values) +
        " rows, more than formation._core.MAX_ARRAY_ELEMENTS = " + std::to_string(kMaxArrayElements) +
        " per column; set a lower output.rate or list output.robots");
  }
}

/// A plan and the scenario it was made from. Immutable once made; shared by the runs made from it.
struct PlanState {
  ScenarioSource source;
  Plan plan;
  io::RowSelection rows;
  double max_samples;  ///< the work budget it was planned within, for its runs too
};

class PyPlan {
 public:
  explicit PyPlan(std::shared_ptr<const PlanState> state) : state_(std::move(state)) {}

  [[nodiscard]] const std::shared_ptr<const PlanState>& state() const noexcept { return state_; }
  [[nodiscard]] const Plan& plan() const noexcept { return state_->plan; }

  [[nodiscard]] py::object info() const { return to_python(io::plan_to_json(plan())); }

  [[nodiscard]] std::vector<std::string> robots() const {
    std::vector<std::string> names;
    for (const RobotPlan& robot : plan().robots) names.push_back(robot.name);
    return names;
  }

  [[nodiscard]] std::size_t robot_index(const py::object& robot) const {
    if (py::isinstance<py::str>(robot)) {
      const std::string name = robot.cast<std::string>();
      if (const auto index = plan().index_of(name)) return *index;
      throw py::key_error("robot '" + name +
                          "' is not in the plan (robots: " + py::str(py::cast(robots())).cast<std::string>() + ")");
    }
    const bool flag = PyBool_Check(robot.ptr()) ||
                      (py::hasattr(robot, "dtype") && robot.attr("dtype").attr("kind").cast<std::string>() == "b");
    if (PyIndex_Check(robot.ptr()) != 0 && !flag) {  // int, numpy integers
      // An array also has __index__ (one element only): anything that is not an integer is refused here.
      const py::object number = py::reinterpret_steal<py::object>(PyNumber_Index(robot.ptr()));
      if (!number) {
        PyErr_Clear();
        throw py::type_error("robot: expected a robot's name or index");
      }
      int overflow = 0;
      const long long index = PyLong_AsLongLongAndOverflow(number.ptr(), &overflow);
      if (overflow != 0 || index < 0 || static_cast<std::size_t>(index) >= plan().robots.size()) {
        throw py::index_error("robot index " + py::str(number).cast<std::string>() + " is not in [0, " +
                              std::to_string(plan().robots.size()) + ")");
      }
      return static_cast<std::size_t>(index);
    }
    throw py::type_error("robot: expected a robot's name or index");
  }

  [[nodiscard]] py::dict reference(const py::object& robot, const py::object& t) const {
    const std::size_t index = robot_index(robot);
    // A float, an int or a NumPy scalar gives floats; anything with a dimension gives arrays. Both
    // are decided by the one conversion, so the output's size is the input's.
    const auto times = finite_vector(t, "t");
    const bool scalar = times.ndim() == 0;
    const std::size_t size = static_cast<std::size_t>(times.size());
    const NamedColumns out({"x", "y", "heading", "v", "omega", "curvature", "v_left", "v_right", "accel"}, size);
    const double* in = times.data();
    {
      py::gil_scoped_release release;
      for (std::size_t i = 0; i < size; ++i) {
        const ReferenceState s = reference_at(plan(), index, in[i]);
        const double row[] = {s.x, s.y, s.heading, s.v, s.omega, s.curvature, s.v_left, s.v_right, s.accel};
        for (std::size_t k = 0; k < std::size(row); ++k) out.column(k)[i] = row[k];
      }
    }
    return out.dict(scalar);
  }

  // The room robot's footprint keeps from the nearest obstacle or arena wall at times t: the signed
  // distance from its reference's centre minus robot.radius; +inf without obstacles or arena.
  [[nodiscard]] py::object clearance(const py::object& robot, const py::object& t) const {
    const std::size_t index = robot_index(robot);
    const bool scalar = py::module_::import("numpy").attr("ndim")(t).cast<int>() == 0;
    const auto times = finite_vector(t, "t");
    const std::size_t size = static_cast<std::size_t>(times.size());
    py::array_t<double> array = new_vector(size);
    double* out = array.mutable_data();
    const double* in = times.data();
    {
      py::gil_scoped_release release;
      const double radius = plan().params.robot.radius;
      for (std::size_t i = 0; i < size; ++i) out[i] = obstacle_distance_at(plan(), index, in[i]).distance - radius;
    }
    if (scalar) return py::float_(out[0]);
    return array;
  }

  [[nodiscard]] py::array_t<double> times() const {
    const TimeGrid& grid = plan().times;
    py::array_t<double> array = new_vector(grid.size());
    double* out = array.mutable_data();
    for (std::size_t k = 0; k < grid.size(); ++k) out[k] = grid[k];
    return array;
  }

  [[nodiscard]] std::string plan_csv() const {
    std::ostringstream csv;
    {
      py::gil_scoped_release release;
      io::write_plan_csv(csv, plan(), state_->rows);
    }
    return csv.str();
  }

  [[nodiscard]] py::dict table() const {
    require_table_rows(state_->rows, plan().times.size(), plan().robots.size());
    return csv_columns(plan_csv());
  }

  [[nodiscard]] std::vector<std::string> write(const std::filesystem::path& out_dir, bool report) const {
    io::check_output_dir(out_dir, state_->source.file);
    py::gil_scoped_release release;
    io::OutputFiles files = io::plan_files(plan(), state_->rows);
    if (report) {
      files.emplace_back("report.html", report::render_report(report::plan_report_data(
                                            state_->source.contents, plan(), title("plan", state_->source.title))));
    }
    return io::write_output_files(out_dir, files);
  }

 private:
  std::shared_ptr<const PlanState> state_;
};

PyPlan make_py_plan(ScenarioSource source, bool allow_infeasible, double max_samples, const py::object& progress) {
  if (!(max_samples >= 1.0 && max_samples <= 1e12)) {
    throw std::invalid_argument("max_samples: " + std::to_string(max_samples) + " is not in [1, 1e12]");
  }
  const std::function<void(double)> report = progress_callback(progress);
  std::shared_ptr<PlanState> state;
  try {
    py::gil_scoped_release release;
    io::check_before_planning(source.contents, max_samples, false);
    Plan plan = plan_scenario(
        source.contents.scenario,
        [&](double fraction, double) {
          if (report) report(fraction);
        },
        max_samples);
    io::RowSelection rows = io::row_selection(source.contents.output, source.contents.scenario, plan);
    state = std::make_shared<PlanState>(PlanState{std::move(source), std::move(plan), std::move(rows), max_samples});
  } catch (const ParameterError& error) {
    throw refusal(error, source);
  }
  if (!allow_infeasible) {
    std::vector<std::string> refusals = state->plan.refusals();
    if (!refusals.empty()) {
      std::string message = "the plan is refused:";
      for (const std::string& reason : refusals) message += "\n  " + reason;
      message += "\n(set leader.time_scaling: auto to slow the leader where needed, or pass allow_infeasible=True)";
      throw InfeasiblePlan(message, std::move(refusals));
    }
  }
  return PyPlan(std::move(state));
}

/// A finished run: its outputs (summary, rows, what the report draws) in its session.
struct RunState {
  std::shared_ptr<const PlanState> plan;
  io::ScenarioFile file;  ///< the plan's, with the run's seed
  std::unique_ptr<report::RunSession> session;
};

class PyRun {
 public:
  explicit PyRun(std::shared_ptr<const RunState> state) : state_(std::move(state)) {}

  [[nodiscard]] PyPlan plan() const { return PyPlan(state_->plan); }
  [[nodiscard]] py::object summary() const { return to_python(io::summary_to_json(state_->session->summary())); }
  [[nodiscard]] py::dict table() const {
    const Plan& plan = state_->plan->plan;
    require_table_rows(state_->plan->rows, state_->session->steps(), plan.robots.size());
    return csv_columns(state_->session->robots_csv());
  }
  [[nodiscard]] std::uint64_t seed() const noexcept { return state_->file.scenario.sim.seed; }

  [[nodiscard]] std::vector<std::string> write(const std::filesystem::path& out_dir, bool report) const {
    const PlanState& plan = *state_->plan;
    io::check_output_dir(out_dir, plan.source.file);
    py::gil_scoped_release release;
    return io::write_output_files(
        out_dir, state_->session->files(report ? std::optional(title("run", plan.source.title)) : std::nullopt));
  }

 private:
  std::shared_ptr<const RunState> state_;
};

PyRun simulate_plan(const PyPlan& plan, std::optional<std::uint64_t> seed, const py::object& progress, int threads) {
  if (threads < 0 || threads > 1024)
    throw std::invalid_argument("threads: " + std::to_string(threads) + " is not in [0, 1024]");
  const std::function<void(double)> report = progress_callback(progress);
  auto state = std::make_shared<RunState>();
  state->plan = plan.state();
  state->file = plan.state()->source.contents;
  if (seed) state->file.scenario.sim.seed = *seed;
  const Plan& p = plan.plan();
  try {
    py::gil_scoped_release release;
    const double max_samples = plan.state()->max_samples;
    require_runnable(state->file.scenario, p, max_samples);
    state->session = std::make_unique<report::RunSession>(state->file, p);
    simulate(state->file.scenario, p, *state->session, report, threads, max_samples);
    static_cast<void>(state->session->finish());
  } catch (const ParameterError& error) {
    throw refusal(error, plan.state()->source);
  }
  return PyRun(std::move(state));
}

// A log given as an (N, k) array: its rows checked as the CSV readers check a file's, named "NAME[row]".
using Rows = py::array_t<double, py::array::c_style | py::array::forcecast>;

Rows log_rows(const py::object& values, const std::string& name, std::initializer_list<py::ssize_t> widths,
              const std::string& columns) {
  Rows rows = Rows::ensure(values);
  if (!rows || rows.ndim() != 2 || std::find(widths.begin(), widths.end(), rows.shape(1)) == widths.end()) {
    throw std::invalid_argument(name + ": expected a path or an (N, k) array with the columns " + columns);
  }
  if (static_cast<std::size_t>(rows.size()) > kMaxArrayElements) {
    throw std::invalid_argument(name + ": more than " + std::to_string(kMaxArrayElements) + " values");
  }
  const auto* data = rows.data();
  for (py::ssize_t i = 0; i < rows.shape(0); ++i) {
    for (py::ssize_t j = 0; j < rows.shape(1); ++j) {
      if (!std::isfinite(data[i * rows.shape(1) + j])) {
        throw std::invalid_argument(name + "[" + std::to_string(i) + "]: column " + std::to_string(j) +
                                    " is not finite");
      }
    }
    if (i > 0 && data[i * rows.shape(1)] < data[(i - 1) * rows.shape(1)]) {
      throw std::invalid_argument(name + "[" + std::to_string(i) +
                                  "]: t is before the previous row's: times must not "
                                  "decrease");
    }
  }
  return rows;
}

std::size_t log_index(double value, const std::string& where, std::size_t count, const std::string& what) {
  if (value != std::floor(value) || value < 0.0 || value >= static_cast<double>(count)) {
    throw std::invalid_argument(where + ": " + format_value(value) + " is not " + what + " (" + std::to_string(count) +
                                " of them)");
  }
  return static_cast<std::size_t>(value);
}

std::vector<TimedRange> ranges_from_python(const py::object& ranges, const Scenario& scenario) {
  const std::size_t anchors = scenario.uwb.anchors.size();
  const std::size_t tags = scenario.uwb.body_tags().size();
  if (py::isinstance<py::str>(ranges)) {
    const std::string path = ranges.cast<std::string>();
    return io::parse_ranges_csv(io::read_log_file(path), path, anchors, tags);
  }
  const Rows rows = log_rows(ranges, "ranges", {3, 4}, "t, anchor, range[, tag]");
  std::vector<TimedRange> out;
  const py::ssize_t width = rows.shape(1);
  for (py::ssize_t i = 0; i < rows.shape(0); ++i) {
    const double* row = rows.data() + i * width;
    const std::string where = "ranges[" + std::to_string(i) + "]";
    if (row[2] < 0.0) throw std::invalid_argument(where + ": range " + format_value(row[2]) + " m is negative");
    out.push_back({row[0], log_index(row[1], where + ": anchor", anchors, "an anchor index of uwb.anchors"),
                   width == 4 ? log_index(row[3], where + ": tag", tags, "a tag index of uwb.tags") : 0, row[2]});
  }
  return out;
}

std::vector<OdometrySample> odometry_from_python(const py::object& odometry) {
  if (odometry.is_none()) return {};
  if (py::isinstance<py::str>(odometry)) {
    const std::string path = odometry.cast<std::string>();
    return io::parse_odometry_csv(io::read_log_file(path), path);
  }
  const Rows rows = log_rows(odometry, "odometry", {3}, "t, v_left, v_right");
  std::vector<OdometrySample> out;
  for (py::ssize_t i = 0; i < rows.shape(0); ++i) {
    const double* row = rows.data() + i * 3;
    out.push_back({row[0], row[1], row[2]});
  }
  return out;
}

std::optional<std::vector<TruthSample>> truth_from_python(const py::object& truth) {
  if (truth.is_none()) return std::nullopt;
  if (py::isinstance<py::str>(truth)) {
    const std::string path = truth.cast<std::string>();
    return io::parse_truth_csv(io::read_log_file(path), path);
  }
  const Rows rows = log_rows(truth, "truth", {3, 4}, "t, x, y[, heading]");
  std::vector<TruthSample> out;
  const py::ssize_t width = rows.shape(1);
  for (py::ssize_t i = 0; i < rows.shape(0); ++i) {
    const double* row = rows.data() + i * width;
    out.push_back({row[0], row[1], row[2], width == 4 ? row[3] : std::numeric_limits<double>::quiet_NaN()});
  }
  return out;
}

// formation.localize: the replay of `formation localize`, its summary as a dict and estimate.csv's columns.
py::dict localize(const py::object& scenario_text, const py::object& scenario_file, const py::object& ranges,
                  const py::object& odometry, const py::object& truth, const py::object& recording,
                  const std::string& robot, const py::object& out_dir, bool report) {
  const ScenarioSource source = !scenario_text.is_none()   ? source_from_text(scenario_text.cast<std::string>())
                                : !scenario_file.is_none() ? source_from_file(scenario_file.cast<std::string>())
                                                           : source_default();
  try {
    const std::optional<std::vector<TruthSample>> truth_rows = truth_from_python(truth);
    io::LocalizeOutcome outcome;
    if (!recording.is_none()) {
      const std::string path = recording.cast<std::string>();
      py::gil_scoped_release release;
      outcome = io::localize_recording(source.contents.scenario, path, robot, truth_rows);
    } else {
      const std::vector<TimedRange> range_rows = ranges_from_python(ranges, source.contents.scenario);
      const std::vector<OdometrySample> odometry_rows = odometry_from_python(odometry);
      py::gil_scoped_release release;
      outcome = io::localize_log(source.contents.scenario, range_rows, odometry_rows, truth_rows);
    }
    if (!out_dir.is_none()) {
      static_cast<void>(io::write_output_files(
          out_dir.cast<std::string>(),
          io::localize_files(source.contents.scenario, outcome,
                             report ? std::optional(title("localize", source.title)) : std::nullopt)));
    }
    const std::vector<EstimateRow>& rows = outcome.replay.estimates;
    py::dict estimate;
    const auto column = [&](const char* name, double EstimateRow::*member) {
      py::array_t<double> values = new_vector(rows.size());
      auto view = values.mutable_unchecked<1>();
      for (std::size_t i = 0; i < rows.size(); ++i) view(static_cast<py::ssize_t>(i)) = rows[i].*member;
      estimate[name] = values;
    };
    column("t", &EstimateRow::t);
    column("x", &EstimateRow::x);
    column("y", &EstimateRow::y);
    column("heading", &EstimateRow::heading);
    column("xx", &EstimateRow::xx);
    column("xy", &EstimateRow::xy);
    column("yy", &EstimateRow::yy);
    py::dict result;
    result["summary"] = to_python(nlohmann::json::parse(io::localize_summary_json(source.contents.scenario, outcome)));
    result["estimate"] = estimate;
    return result;
  } catch (const io::LogFileError& error) {
    throw std::invalid_argument(error.what());
  } catch (const ParameterError& error) {
    throw refusal(error, source);  // planning the scenario of a recording
  }
}

}  // namespace
}  // namespace formation::python

PYBIND11_MODULE(_core, module) {
  namespace py = pybind11;
  using namespace formation::python;
  using namespace pybind11::literals;
  module.doc() = "The compiled part of the formation module; use `import formation`.";
  register_errors(module);

  module.def("default_scenario",
             [] { return to_python(formation::io::scenario_to_json(formation::io::ScenarioFile{})); });
  module.def("load_scenario", [](const std::filesystem::path& file) {
    return to_python(formation::io::scenario_to_json(source_from_file(file).contents));
  });
  module.def(
      "plan_from_text",
      [](const std::string& text, bool allow_infeasible, double max_samples, const py::object& progress) {
        return make_py_plan(source_from_text(text), allow_infeasible, max_samples, progress);
      },
      "text"_a, "allow_infeasible"_a, "max_samples"_a, "progress"_a);
  module.def(
      "plan_from_file",
      [](const std::filesystem::path& file, bool allow_infeasible, double max_samples, const py::object& progress) {
        return make_py_plan(source_from_file(file), allow_infeasible, max_samples, progress);
      },
      "file"_a, "allow_infeasible"_a, "max_samples"_a, "progress"_a);
  module.def(
      "plan_default",
      [](bool allow_infeasible, double max_samples, const py::object& progress) {
        return make_py_plan(source_default(), allow_infeasible, max_samples, progress);
      },
      "allow_infeasible"_a, "max_samples"_a, "progress"_a);
  module.def("simulate", &simulate_plan, "plan"_a, "seed"_a, "progress"_a, "threads"_a);
  module.def("localize", &localize, "scenario_text"_a, "scenario_file"_a, "ranges"_a, "odometry"_a, "truth"_a,
             "recording"_a, "robot"_a, "out_dir"_a, "report"_a);
  module.attr("DEFAULT_MAX_SAMPLES") = formation::kDefaultMaxSamples;
  module.attr("MAX_ARRAY_ELEMENTS") = kMaxArrayElements;

  py::class_<PyPlan>(module, "Plan", "Every robot's reference over time; made by formation.plan().")
      .def_property_readonly("info", &PyPlan::info, "What plan.json holds, as a dict.")
      .def_property_readonly("robots", &PyPlan::robots, "The robots' names, the leader first.")
      .def_property_readonly(
          "duration", [](const PyPlan& p) { return p.plan().leader.duration(); }, "s, the leader's motion.")
      .def_property_readonly("times", &PyPlan::times, "s, the plan's samples (every sim.dt, the last at the duration).")
      .def("reference", &PyPlan::reference, "robot"_a, "t"_a, "The exact reference of one robot at times t (s).")
      .def("clearance", &PyPlan::clearance, "robot"_a, "t"_a,
           "m a robot's footprint keeps from the nearest obstacle or arena wall at times t (+inf without any).")
      .def("table", &PyPlan::table, "plan.csv's columns as NumPy arrays.")
      .def("write", &PyPlan::write, "out_dir"_a, py::arg("report").noconvert() = true,
           "Writes the files of `formation plan`.");

  py::class_<PyRun>(module, "Run", "A simulated run of a plan; made by formation.simulate().")
      .def_property_readonly("plan", &PyRun::plan, "The plan it ran.")
      .def_property_readonly("summary", &PyRun::summary, "What summary.json holds, as a dict.")
      .def_property_readonly("seed", &PyRun::seed, "The seed of its random generators.")
      .def("table", &PyRun::table, "robots.csv's columns as NumPy arrays.")
      .def("write", &PyRun::write, "out_dir"_a, py::arg("report").noconvert() = true,
           "Writes the files of `formation run`.");

  add_building_blocks(module);
}
