#pragma once
// One table of names per enum: to_string() reads it, and so does the scenario loader, so that the names
// a file accepts are the names the outputs write.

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

}  // namespace formation
