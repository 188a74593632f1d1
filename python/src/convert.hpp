#pragma once
// Conversions between the library's values and Python's: JSON documents as nested dicts and lists,
// NumPy arrays in and out, and the exceptions the module raises.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <nlohmann/json.hpp>

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace formation::python {

namespace py = pybind11;

/// A scenario key or value that is refused: becomes formation.ScenarioError (a ValueError) with `key`.
class ScenarioRefusal : public std::runtime_error {
 public:
  ScenarioRefusal(const std::string& message, std::string key) : std::runtime_error(message), key_(std::move(key)) {}
  [[nodiscard]] const std::string& key() const noexcept { return key_; }

 private:
  std::string key_;
};

/// A plan that breaks a limit: becomes formation.InfeasiblePlanError (a ValueError) with `violations`.
class InfeasiblePlan : public std::runtime_error {
 public:
  InfeasiblePlan(const std::string& message, std::vector<std::string> violations)
      : std::runtime_error(message), violations_(std::move(violations)) {}
  [[nodiscard]] const std::vector<std::string>& violations() const noexcept { return violations_; }

 private:
  std::vector<std::string> violations_;
};

/// Registers ScenarioError and InfeasiblePlanError in `module` and translates the exceptions above (and the
/// library's OutputError, as OSError) into them.
void register_errors(py::module_& module);

/// A JSON document as Python values: objects as dicts (in the document's key order), arrays as lists.
[[nodiscard]] py::object to_python(const nlohmann::json& value);

/// The most elements one vectorised call takes or returns: 10⁷ (80 MB per float64 array).
inline constexpr std::size_t kMaxArrayElements = 10'000'000;

/// A 1-D float64 array of a Python float or array-like (copied only when it is not one already). Throws
/// std::invalid_argument naming `name` for more than kMaxArrayElements, more than one dimension or a
/// value that is not finite.
[[nodiscard]] py::array_t<double, py::array::c_style | py::array::forcecast> finite_vector(const py::object& values,
                                                                                         const std::string& name);

/// A new 1-D float64 array of `size` elements.
[[nodiscard]] py::array_t<double> new_vector(std::size_t size);

}  // namespace formation::python
