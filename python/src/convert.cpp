#include "convert.hpp"

#include <cmath>

#include "formation/core/validation.hpp"
#include "formation/io/plan_output.hpp"

namespace formation::python {

namespace {

// Created once at import; the module keeps them alive for the interpreter's life.
PyObject* scenario_error = nullptr;
PyObject* infeasible_plan_error = nullptr;

void raise(PyObject* type, const char* message, const char* attribute, const py::object& value) {
  const py::object error = py::reinterpret_borrow<py::object>(type)(message);
  error.attr(attribute) = value;
  PyErr_SetObject(type, error.ptr());
}

}  // namespace

void register_errors(py::module_& module) {
  scenario_error = PyErr_NewExceptionWithDoc(
      "formation.ScenarioError",
      "A scenario key or value is refused. The message names the dotted key (`leader.max_speed: ...`), "
      "and `key` holds it; a file's message starts with `file:line:`.",
      PyExc_ValueError, nullptr);
  infeasible_plan_error = PyErr_NewExceptionWithDoc(
      "formation.InfeasiblePlanError",
      "The plan breaks a wheel limit or the minimum separation. `violations` lists every refusal; "
      "pass allow_infeasible=True to get the plan anyway.",
      PyExc_ValueError, nullptr);
  module.add_object("ScenarioError", py::handle(scenario_error));
  module.add_object("InfeasiblePlanError", py::handle(infeasible_plan_error));
  py::register_exception_translator([](std::exception_ptr pointer) {
    try {
      if (pointer) std::rethrow_exception(pointer);
    } catch (const ScenarioRefusal& error) {
      raise(scenario_error, error.what(), "key", py::str(error.key()));
    } catch (const InfeasiblePlan& error) {
      raise(infeasible_plan_error, error.what(), "violations", py::cast(error.violations()));
    } catch (const ParameterError& error) {
      raise(scenario_error, error.what(), "key", py::str(error.field()));
    } catch (const io::OutputError& error) {
      PyErr_SetString(PyExc_OSError, error.what());
    }
  });
}

py::object to_python(const nlohmann::json& value) {
  switch (value.type()) {
    case nlohmann::json::value_t::object: {
      py::dict dict;
      for (const auto& [key, item] : value.items()) dict[py::str(key)] = to_python(item);
      return dict;
    }
    case nlohmann::json::value_t::array: {
      py::list list;
      for (const nlohmann::json& item : value) list.append(to_python(item));
      return list;
    }
    case nlohmann::json::value_t::string:
      return py::str(value.get<std::string>());
    case nlohmann::json::value_t::boolean:
      return py::bool_(value.get<bool>());
    case nlohmann::json::value_t::number_integer:
      return py::int_(value.get<std::int64_t>());
    case nlohmann::json::value_t::number_unsigned:
      return py::int_(value.get<std::uint64_t>());
    case nlohmann::json::value_t::number_float:
      return py::float_(value.get<double>());
    default:
      return py::none();
  }
}

py::array_t<double, py::array::c_style | py::array::forcecast> finite_vector(const py::object& values,
                                                                           const std::string& name) {
  auto array = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(values);
  if (!array) throw std::invalid_argument(name + ": expected a number or an array of numbers");
  if (array.ndim() > 1) {
    throw std::invalid_argument(name + ": expected a number or a 1-D array, got " + std::to_string(array.ndim()) +
                                " dimensions");
  }
  const std::size_t size = static_cast<std::size_t>(array.size());
  if (size > kMaxArrayElements) {
    throw std::invalid_argument(name + ": " + std::to_string(size) + " values is more than the limit of " +
                                std::to_string(kMaxArrayElements));
  }
  const double* data = array.data();
  for (std::size_t i = 0; i < size; ++i) {
    if (!std::isfinite(data[i])) {
      throw std::invalid_argument(name + "[" + std::to_string(i) + "]: " + std::to_string(data[i]) + " is not finite");
    }
  }
  return array;
}

py::array_t<double> new_vector(std::size_t size) { return py::array_t<double>(static_cast<py::ssize_t>(size)); }

}  // namespace formation::python
