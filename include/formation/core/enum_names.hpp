#pragma once
// One table of names per enum: to_string() reads it, and so do the parsers (the scenario loader, the
// command line), so that the names an input accepts are the names the outputs write. Every enum with
// names has its table, `k<Enum>Names`, next to it.

#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace formation {

template <class Enum>
struct EnumName {
  Enum value;
  std::string_view name;
};

/// The name of `value` in `names`; "unknown" when the table lacks it.
template <class Enum>
[[nodiscard]] std::string enum_name(std::span<const EnumName<Enum>> names, Enum value) {
  for (const EnumName<Enum>& entry : names) {
    if (entry.value == value) return std::string(entry.name);
  }
  return "unknown";
}

/// The value named `name` in `names`; empty when none is.
template <class Enum>
[[nodiscard]] std::optional<Enum> enum_value(std::span<const EnumName<Enum>> names, std::string_view name) {
  for (const EnumName<Enum>& entry : names) {
    if (entry.name == name) return entry.value;
  }
  return std::nullopt;
}

}  // namespace formation
