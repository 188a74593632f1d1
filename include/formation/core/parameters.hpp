#pragma once
// Parameter keys declared once: each parameter struct lists its members with their key, unit, range and
// meaning (`static const std::vector<Key<T>>& keys()`); its validate() checks the ranges from that list,
// and the scenario file's loader, key table and default file are built from it (docs/design.md,
// "Scenario keys: declared once"). The member initialisers are the defaults.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/core/enum_names.hpp"
#include "formation/core/validation.hpp"

namespace formation {

/// A limit as the key table and the messages print it: powers of ten from 1e5 up and from 1e-4 down as
/// "1e6", "1e-5"; the rest as format_value does ("0.001", "10000", "360").
[[nodiscard]] inline std::string limit_text(double value) {
  if (value != 0.0 && std::isfinite(value)) {
    const double exponent = std::round(std::log10(std::abs(value)));
    if ((exponent >= 5.0 || exponent <= -4.0) && std::abs(value) == std::pow(10.0, exponent)) {
      return std::string(value < 0.0 ? "-" : "") + "1e" + std::to_string(static_cast<int>(exponent));
    }
  }
  return format_value(value);
}

/// The values a numeric key accepts, [min, max] (or [min, max) when max_open). `words` says how a
/// refusal reads.
struct Range {
  enum class Words {
    bounds,    ///< "v unit must be at least min unit" or "... at most max unit"
    positive,  ///< as bounds, except that v <= 0 "must be greater than 0"
    within,    ///< "v must be within [min, max]" (the words of the probabilities and formation.count)
  };
  double min{-std::numeric_limits<double>::infinity()};
  double max{std::numeric_limits<double>::infinity()};
  Words words{Words::bounds};
  bool max_open{false};
  std::string_view note;  ///< what the key table adds to the interval, e.g. a cross-check with another key

  /// The interval as the key table prints it: "[0.001, 100]", "[0, 1)", "[0.1, 1000]; at most 1/sim.dt".
  [[nodiscard]] std::string text() const {
    return "[" + limit_text(min) + ", " + limit_text(max) + (max_open ? ")" : "]") +
           (note.empty() ? "" : "; " + std::string(note));
  }

  /// Why `value` (in `unit`) is refused, or "" when it is accepted.
  [[nodiscard]] std::string refusal(double value, std::string_view unit) const {
    const bool below = value < min;
    const bool above = max_open ? value >= max : value > max;
    if (std::isfinite(value) && !below && !above) return "";
    const std::string v = format_value(value);
    if (!std::isfinite(value)) return v + " is not a finite number";
    if (words == Words::within) {
      return v + " must be within [" + limit_text(min) + ", " + limit_text(max) + (max_open ? ")" : "]");
    }
    if (below && words == Words::positive && !(value > 0.0)) return v + " must be greater than 0";
    const std::string u = unit.empty() ? "" : " " + std::string(unit);
    if (below) return min == 0.0 ? v + " must be at least 0" : v + u + " must be at least " + limit_text(min) + u;
    return v + u + " must be at most " + limit_text(max) + u;
  }
};

[[nodiscard]] constexpr Range bounds(double min, double max, std::string_view note = {}) {
  return {min, max, Range::Words::bounds, false, note};
}
[[nodiscard]] constexpr Range positive(double min, double max, std::string_view note = {}) {
  return {min, max, Range::Words::positive, false, note};
}
[[nodiscard]] constexpr Range within(double min, double max, bool max_open = false) {
  return {min, max, Range::Words::within, max_open, {}};
}

/// Throws ParameterError(key, range.refusal(...)) when `value` is outside `range`.
inline void require_within(const std::string& key, double value, const Range& range, std::string_view unit) {
  if (std::string refusal = range.refusal(value, unit); !refusal.empty()) throw ParameterError(key, refusal);
}

/// Why an angle of `radians` is refused by `range` (in degrees), or "": compared in rad, so that a value
/// given within the range in degrees stays accepted after its conversion.
[[nodiscard]] inline std::string angle_refusal(double radians, const Range& range) {
  if (radians >= deg_to_rad(range.min) && radians <= deg_to_rad(range.max)) return "";
  return range.refusal(rad_to_deg(radians), "deg");
}

/// "N items given, at most L are allowed": a list longer than its key's limit.
[[nodiscard]] inline std::string list_refusal(std::size_t count, std::size_t limit) {
  return std::to_string(count) + " items given, at most " + std::to_string(limit) + " are allowed";
}

// The ranges several keys share. Generous for real robots and research; each keeps every product the
// planner and the simulator form (v²/a, t·v, R·J/Kt, gains × errors) far inside double's range.
inline constexpr Range kCoordinate = bounds(-1e6, 1e6);    // m: a 2000 km square, any site of a formation
inline constexpr Range kHeading = bounds(-360.0, 360.0);   // deg: one turn either way
inline constexpr Range kSpeed = positive(1e-3, 100.0);     // m/s: 1 mm/s (micro-robots) to 360 km/h
inline constexpr Range kAccel = positive(1e-3, 1000.0);    // m/s^2: up to 100 g
inline constexpr Range kOffset = bounds(-1e4, 1e4);        // m: a follower within 10 km of its leader
inline constexpr Range kFaultTime = bounds(0.0, 1e6);      // s: as long as the longest sim.duration
inline constexpr Range kStdDev = positive(1e-9, 1e3);      // a standard deviation that must be > 0
inline constexpr Range kNoise = bounds(0.0, 1e3);          // a standard deviation that may be 0 (no noise)
inline constexpr Range kGain = bounds(0.0, 1e4);           // PID and Kanayama gains
inline constexpr Range kMismatch = positive(0.01, 100.0);  // factor of a simulated motor on the nominal one
inline constexpr Range kProbability = within(0.0, 1.0);

/// What a key holds, and so how a file gives it.
enum class KeyKind {
  real,           ///< a double in `unit`
  angle,          ///< a double in rad, given and ranged in degrees (keys ending in _deg)
  integer,        ///< an int
  optional_real,  ///< a std::optional<double>: null or a number
  seed,           ///< a std::uint64_t
  choice,         ///< an enum, by name
  list,           ///< a list of items, at most `max_items`; the loader reads its items
};

/// One key of a parameter struct `T`: its name below the struct's prefix, its unit, range and meaning,
/// and how to reach the member (whose initialiser is the default).
template <class T>
struct Key {
  std::string name;  ///< "start.x", "max_speed"
  KeyKind kind{KeyKind::real};
  std::string unit;
  std::string doc;
  Range range{};        ///< real, angle (in degrees), integer, optional_real
  std::string section;  ///< the file's section when it is not the struct's prefix ("control" for sim's odometry_noise)
  std::size_t max_items{0};  ///< list: the longest list accepted
  std::string range_text;    ///< the key table's range when it is not derived from `range` (lists, seeds)

  std::function<double&(T&)> real;                     ///< real, angle
  std::function<int&(T&)> integer;                     ///< integer
  std::function<std::optional<double>&(T&)> optional;  ///< optional_real
  std::function<std::uint64_t&(T&)> seed;              ///< seed
  std::vector<std::string> choices;                    ///< choice: the names, in declaration order
  std::function<std::size_t(const T&)> choice_index;   ///< choice: which of `choices` the value is
  std::function<void(T&, std::size_t)> set_choice;     ///< choice
  std::function<std::size_t(const T&)> size;           ///< list: its length

  /// The dotted key under `prefix` ("leader.start.x"), or under `section` when the key has one.
  [[nodiscard]] std::string key(std::string_view prefix) const {
    return join_key(section.empty() ? prefix : section, name);
  }

  /// The accepted values as the key table prints them.
  [[nodiscard]] std::string table_range() const {
    if (!range_text.empty()) return range_text;
    switch (kind) {
      case KeyKind::real:
      case KeyKind::angle:
      case KeyKind::integer: return range.text();
      case KeyKind::optional_real: return "null or " + range.text();
      default: return "";
    }
  }

  /// Why the member's value in `value` is refused ("" when accepted): the range of a numeric key, the
  /// length of a list.
  [[nodiscard]] std::string refusal(const T& value) const {
    T& v = const_cast<T&>(value);  // the accessors only read here
    switch (kind) {
      case KeyKind::real: return range.refusal(real(v), unit);
      case KeyKind::angle: return angle_refusal(real(v), range);
      case KeyKind::integer: return range.refusal(integer(v), unit);
      case KeyKind::optional_real: return optional(v) ? range.refusal(*optional(v), unit) : std::string();
      case KeyKind::list: return size(value) > max_items ? list_refusal(size(value), max_items) : std::string();
      default: return "";
    }
  }
};

template <class T>
[[nodiscard]] Key<T> make_key(std::string name, KeyKind kind, std::string unit, std::string doc, Range range = {}) {
  Key<T> k;
  k.name = std::move(name);
  k.kind = kind;
  k.unit = std::move(unit);
  k.doc = std::move(doc);
  k.range = range;
  return k;
}

template <class T>
[[nodiscard]] Key<T> real_key(std::string name, std::string unit, std::string doc, Range range,
                              std::function<double&(T&)> member) {
  Key<T> k = make_key<T>(std::move(name), KeyKind::real, std::move(unit), std::move(doc), range);
  k.real = std::move(member);
  return k;
}

template <class T>
[[nodiscard]] Key<T> real_key(std::string name, std::string unit, std::string doc, Range range, double T::*member) {
  return real_key<T>(std::move(name), std::move(unit), std::move(doc), range,
                     [member](T& t) -> double& { return t.*member; });
}

/// An angle held in rad and given in degrees, within kHeading.
template <class T>
[[nodiscard]] Key<T> angle_key(std::string name, std::string doc, std::function<double&(T&)> member) {
  Key<T> k = make_key<T>(std::move(name), KeyKind::angle, "deg", std::move(doc), kHeading);
  k.real = std::move(member);
  return k;
}

template <class T>
[[nodiscard]] Key<T> integer_key(std::string name, std::string doc, Range range, int T::*member) {
  Key<T> k = make_key<T>(std::move(name), KeyKind::integer, "", std::move(doc), range);
  k.integer = [member](T& t) -> int& { return t.*member; };
  return k;
}

template <class T>
[[nodiscard]] Key<T> optional_key(std::string name, std::string unit, std::string doc, Range range,
                                  std::optional<double> T::*member) {
  Key<T> k = make_key<T>(std::move(name), KeyKind::optional_real, std::move(unit), std::move(doc), range);
  k.optional = [member](T& t) -> std::optional<double>& { return t.*member; };
  return k;
}

template <class T>
[[nodiscard]] Key<T> seed_key(std::string name, std::string doc, std::uint64_t T::*member) {
  Key<T> k = make_key<T>(std::move(name), KeyKind::seed, "", std::move(doc));
  k.range_text = "[0, 2^64 - 1]";
  k.seed = [member](T& t) -> std::uint64_t& { return t.*member; };
  return k;
}

/// An enum by name: `names` (kPathKindNames, ...) gives the names; the unit column lists them.
template <class T, class Enum>
[[nodiscard]] Key<T> choice_key(std::string name, std::string doc, std::span<const EnumName<Enum>> names,
                                Enum T::*member) {
  Key<T> k = make_key<T>(std::move(name), KeyKind::choice, "", std::move(doc));
  std::vector<Enum> values;
  for (const EnumName<Enum>& entry : names) {
    k.choices.emplace_back(entry.name);
    k.unit += (k.unit.empty() ? "" : " | ") + std::string(entry.name);
    values.push_back(entry.value);
  }
  k.choice_index = [member, values](const T& t) {
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (values[i] == t.*member) return i;
    }
    return values.size();
  };
  k.set_choice = [member, values](T& t, std::size_t i) { t.*member = values.at(i); };
  return k;
}

/// A list of at most `max_items`; `items` says what each item holds, for the key table. The loader reads
/// the items; validate() checks the length from here and each item in code.
template <class T, class Item>
[[nodiscard]] Key<T> list_key(std::string name, std::string unit, std::string doc, std::size_t max_items,
                              std::string items, std::vector<Item> T::*member) {
  Key<T> k = make_key<T>(std::move(name), KeyKind::list, std::move(unit), std::move(doc));
  k.max_items = max_items;
  k.range_text = "at most " + std::to_string(max_items) + " items" + (items.empty() ? "" : "; " + items);
  k.size = [member](const T& t) { return (t.*member).size(); };
  return k;
}

/// A key of the struct `Inner` reached through `member` of `Outer`, as a key of `Outer` under `prefix` (or
/// its own section): how an aggregate (a Scenario, ControlParams' gains) lists its parts' keys without
/// repeating them.
template <class Outer, class Inner>
[[nodiscard]] Key<Outer> lift(const Key<Inner>& key, std::string_view prefix, std::function<Inner&(Outer&)> member) {
  Key<Outer> out = make_key<Outer>(key.key(prefix), key.kind, key.unit, key.doc, key.range);
  out.max_items = key.max_items;
  out.range_text = key.range_text;
  if (key.real) out.real = [f = key.real, member](Outer& o) -> double& { return f(member(o)); };
  if (key.integer) out.integer = [f = key.integer, member](Outer& o) -> int& { return f(member(o)); };
  if (key.optional)
    out.optional = [f = key.optional, member](Outer& o) -> std::optional<double>& { return f(member(o)); };
  if (key.seed) out.seed = [f = key.seed, member](Outer& o) -> std::uint64_t& { return f(member(o)); };
  out.choices = key.choices;
  if (key.choice_index) {
    out.choice_index = [f = key.choice_index, member](const Outer& o) { return f(member(const_cast<Outer&>(o))); };
    out.set_choice = [f = key.set_choice, member](Outer& o, std::size_t i) { f(member(o), i); };
  }
  if (key.size) out.size = [f = key.size, member](const Outer& o) { return f(member(const_cast<Outer&>(o))); };
  return out;
}

/// Appends every key of `Inner` lifted under `prefix` through `member`.
template <class Outer, class Inner>
void append_keys(std::vector<Key<Outer>>& out, std::string_view prefix, const std::vector<Key<Inner>>& keys,
                 Inner Outer::*member) {
  for (const Key<Inner>& key : keys)
    out.push_back(lift<Outer, Inner>(key, prefix, [member](Outer& o) -> Inner& { return o.*member; }));
}

/// Checks every declared key of `value` (ranges, list lengths) under `prefix`; throws ParameterError
/// naming the first refused key. Cross-field rules stay in the struct's validate().
template <class T>
void validate_keys(const T& value, std::string_view prefix, const std::vector<Key<T>>& keys) {
  for (const Key<T>& key : keys) {
    if (std::string refusal = key.refusal(value); !refusal.empty()) throw ParameterError(key.key(prefix), refusal);
  }
}

}  // namespace formation
