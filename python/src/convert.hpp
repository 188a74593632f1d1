#pragma once
// Conversions between the library's values and Python's: JSON documents as nested dicts and lists,
// NumPy arrays in and out, and the exceptions the module raises.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <nlohmann/json.hpp>

#include <cstddef>
#include <initializer_list>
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

/// A C-contiguous float64 array, as the conversions below give them.
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// The most elements one vectorised call takes or returns: 10⁷ (80 MB per float64 array).
inline constexpr std::size_t kMaxArrayElements = 10'000'000;

/// A C-contiguous float64 array of a number or an array-like of numbers (ints or floats), converted
/// once: an object whose __array__ gives another array each time is read once, and every check is made
/// on what that read gave. Throws py::type_error naming `name` for anything else (str, bytes, bool,
/// complex, objects), as NumPy would otherwise read "3" or True as numbers.
[[nodiscard]] DoubleArray numeric_array(const py::object& values, const std::string& name);

/// numeric_array of 0 or 1 dimensions (a 0-D array for a number). Throws std::invalid_argument naming
/// `name` for more than kMaxArrayElements, more than one dimension or a value that is not finite.
[[nodiscard]] DoubleArray finite_vector(const py::object& values, const std::string& name);

/// A new 1-D float64 array of `size` elements.
[[nodiscard]] py::array_t<double> new_vector(std::size_t size);

/// Named float64 columns of one size: filled through column(k) (also with the GIL released), then handed to
/// Python as a dict of arrays, or of floats for a query that was a scalar.
class NamedColumns {
 public:
  NamedColumns(std::initializer_list<const char*> names, std::size_t size);
  [[nodiscard]] double* column(std::size_t k) const { return data_[k]; }
  [[nodiscard]] py::dict dict(bool scalar = false) const;

 private:
  std::vector<const char*> names_;
  std::vector<py::array_t<double>> arrays_;
  std::vector<double*> data_;
};

}  // namespace formation::python
