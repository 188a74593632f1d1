#pragma once
// Parameter validation shared by every parameter struct: one rule per helper, so that each
// message names the field, the value and the limit in the same words.

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

namespace formation {

/// A configuration value broke a rule. `field()` is the dotted scenario key ("leader.max_speed"),
/// so that a loader can point at the line of the file that set it.
class ParameterError : public std::invalid_argument {
 public:
  ParameterError(std::string field, const std::string& message)
      : std::invalid_argument(field + ": " + message), field_(std::move(field)) {}
  [[nodiscard]] const std::string& field() const noexcept { return field_; }

 private:
  std::string field_;
};

/// Joins a prefix and a member name into a dotted key; an empty prefix gives the bare name.
[[nodiscard]] inline std::string join_key(std::string_view prefix, std::string_view name) {
  if (prefix.empty()) return std::string(name);
  return std::string(prefix) + "." + std::string(name);
}

[[nodiscard]] inline std::string format_value(double value) {
  std::ostringstream out;
  out.precision(12);
  out << value;
  return out.str();
}

inline void require_finite(const std::string& field, double value) {
  if (!std::isfinite(value)) throw ParameterError(field, format_value(value) + " is not a finite number");
}

inline void require_positive(const std::string& field, double value) {
  require_finite(field, value);
  if (!(value > 0.0)) throw ParameterError(field, format_value(value) + " must be greater than 0");
}

inline void require_non_negative(const std::string& field, double value) {
  require_finite(field, value);
  if (!(value >= 0.0)) throw ParameterError(field, format_value(value) + " must be at least 0");
}

inline void require_in_range(const std::string& field, double value, double low, double high) {
  require_finite(field, value);
  if (value < low || value > high) {
    throw ParameterError(
        field, format_value(value) + " must be within [" + format_value(low) + ", " + format_value(high) + "]");
  }
}

inline void require_less(const std::string& field, double value, const std::string& limit_name, double limit) {
  require_finite(field, value);
  if (!(value < limit)) {
    throw ParameterError(field,
                         format_value(value) + " must be less than " + limit_name + " (" + format_value(limit) + ")");
  }
}

}  // namespace formation
