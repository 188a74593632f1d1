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
    case nlohmann::json::value_t::string: return py::str(value.get<std::string>());
    case nlohmann::json::value_t::boolean: return py::bool_(value.get<bool>());
    case nlohmann::json::value_t::number_integer: return py::int_(value.get<std::int64_t>());
    case nlohmann::json::value_t::number_unsigned: return py::int_(value.get<std::uint64_t>());
    case nlohmann::json::value_t::number_float: return py::float_(value.get<double>());
    default: return py::none();
  }
}

DoubleArray numeric_array(const py::object& values, const std::string& name) {
  const std::string expected = name + ": expected a number or an array of numbers, not ";
  if (py::isinstance<py::str>(values) || py::isinstance<py::bytes>(values) || PyBool_Check(values.ptr())) {
    throw py::type_error(expected + py::str(values.get_type().attr("__name__")).cast<std::string>());
  }
  // The one conversion: NumPy calls __array__ (or reads the sequence) here and nowhere else.
  const py::array read = py::module_::import("numpy").attr("asarray")(values);
  const char kind = read.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u') {
    const std::string of = kind == 'U'   ? "str"
                           : kind == 'S' ? "bytes"
                           : kind == 'b' ? "bool"
                           : kind == 'c' ? "complex"
                           : kind == 'O' ? "objects"
                                         : py::str(read.dtype()).cast<std::string>();
    throw py::type_error(expected + "an array of " + of);
  }
  auto array = DoubleArray::ensure(read);
  if (!array) throw py::type_error(expected + py::str(read.dtype()).cast<std::string>());
  return array;
}

DoubleArray finite_vector(const py::object& values, const std::string& name) {
  auto array = numeric_array(values, name);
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

NamedColumns::NamedColumns(std::initializer_list<const char*> names, std::size_t size) : names_(names) {
  for (std::size_t k = 0; k < names_.size(); ++k) {
    arrays_.push_back(new_vector(size));
    data_.push_back(arrays_.back().mutable_data());
  }
}

py::dict NamedColumns::dict(bool scalar) const {
  py::dict result;
  for (std::size_t k = 0; k < names_.size(); ++k) {
    if (scalar) {
      result[names_[k]] = py::float_(data_[k][0]);
    } else {
      result[names_[k]] = arrays_[k];
    }
  }
  return result;
}

}  // namespace formation::python
