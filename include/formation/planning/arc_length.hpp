#pragma once
// Arc length of a path (paper eq 4) and its inverse, so that the pose at any distance s is known.

#include <vector>

#include "formation/planning/path.hpp"

namespace formation {

/// Cumulative arc length on a fine grid of the path parameter, each cell integrated by 16-point
/// Gauss–Legendre quadrature: the integrand |p'(u)| is smooth, so the relative error is far below 1e-12.
class ArcLengthTable {
 public:
  /// `cells_per_segment` grid cells on every polynomial segment.
  explicit ArcLengthTable(const Path& path, int cells_per_segment = 64);

  /// S_max, the length of the whole path (eq 4).
  [[nodiscard]] double length() const noexcept { return cumulative_.back(); }

  /// s(u): arc length from the start to global parameter u.
  [[nodiscard]] double arc_length_at(double u) const;

  /// u(s): the parameter at arc length s (clamped to [0, length()]), by safeguarded Newton iteration
  /// on s(u) − s with ds/du = |p'(u)|, to 1e-12 m (or 4 units in the last place of s, when larger).
  [[nodiscard]] double parameter_at(double s) const;

  [[nodiscard]] const Path& path() const noexcept { return path_; }

 private:
  friend class ArcLengthCursor;
  [[nodiscard]] double integrate(double u0, double u1) const;

  Path path_;
  std::vector<double> knots_;       // parameter at each cell boundary
  std::vector<double> cumulative_;  // arc length at each cell boundary
};

/// u(s) for arc lengths asked for mostly in order (a plan's samples): Newton on s(u) − s started from the
/// previous root, with the arc length from it by 4-point Gauss–Legendre over the short step (exact for degree
/// 7; a step spans at most 1/64 of a table cell, so its truncation is far below rounding) and the running
/// arc length carried as a double-double sum, so that nothing accumulates over many steps. Any other query
/// (a jump back, or further than the step) is the table's exact inversion. Within 1e-12 m of
/// ArcLengthTable::parameter_at's arc length (tests/planning/test_arc_length).
class ArcLengthCursor {
 public:
  explicit ArcLengthCursor(const ArcLengthTable& arc) : arc_(arc) {}
  ArcLengthCursor(ArcLengthTable&&) = delete;  // it keeps a reference

  /// u(s), clamped to [0, length()] as ArcLengthTable::parameter_at.
  [[nodiscard]] double parameter_at(double s);

 private:
  // The table's exact inversion, which also re-anchors the cursor at the root.
  double restart(double s);

  const ArcLengthTable& arc_;
  bool anchored_{false};
  std::size_t cell_{0};  // the table cell that holds u_
  double u_{0.0};        // the previous root
  double s_high_{0.0};   // s(u_) = s_high_ + s_low_
  double s_low_{0.0};
};

/// ∫ |p'(u)| du over [u0, u1] by Gauss–Legendre quadrature with 16 nodes (exact for degree 31).
[[nodiscard]] double gauss_legendre_length(const Path& path, double u0, double u1);
/// The same on one segment's own parameter, unclamped: beyond [0, 1] the polynomial continues.
[[nodiscard]] double gauss_legendre_length(const PolynomialSegment& segment, double u0, double u1);

}  // namespace formation
