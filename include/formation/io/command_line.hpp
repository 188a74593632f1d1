#pragma once
// Checks of the command-line options' values, shared by every subcommand (CLI11).

#include <CLI/CLI.hpp>

#include <cmath>
#include <string>

#include "formation/core/validation.hpp"

namespace formation::io {

/// A CLI11 check that a number option is finite and within [min, max] (in `unit`). CLI11's own Range
/// and PositiveNumber let NaN through (every comparison with NaN is false) and print their bound of
/// 1.8e308 in full; this one refuses NaN and infinities and prints bounds as the scenario keys do.
[[nodiscard]] inline CLI::Validator finite_number(double min, double max, const std::string& unit = {}) {
  const std::string u = unit.empty() ? "" : " " + unit;
  const std::string description = "finite, in [" + format_value(min) + ", " + format_value(max) + "]" + u;
  return CLI::Validator(
      [min, max, u](std::string& text) -> std::string {
        double value = 0.0;
        if (!CLI::detail::lexical_cast(text, value)) return text + " is not a number";
        if (!std::isfinite(value)) return text + " is not a finite number";
        if (value < min) return text + " must be at least " + format_value(min) + u;
        if (value > max) return text + " must be at most " + format_value(max) + u;
        return {};
      },
      description);
}

/// A CLI11 check that a number option is finite and greater than 0, at most `max`.
[[nodiscard]] inline CLI::Validator finite_positive(double max, const std::string& unit = {}) {
  const std::string u = unit.empty() ? "" : " " + unit;
  return CLI::Validator(
      [max, u](std::string& text) -> std::string {
        double value = 0.0;
        if (!CLI::detail::lexical_cast(text, value)) return text + " is not a number";
        if (!std::isfinite(value)) return text + " is not a finite number";
        if (!(value > 0.0)) return text + " must be greater than 0";
        if (value > max) return text + " must be at most " + format_value(max) + u;
        return {};
      },
      "finite, in (0, " + format_value(max) + "]" + u);
}

}  // namespace formation::io
