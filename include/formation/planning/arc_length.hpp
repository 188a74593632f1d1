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
  /// on s(u) − s with ds/du = |p'(u)|, to 1e-12 m.
  [[nodiscard]] double parameter_at(double s) const;

  [[nodiscard]] const Path& path() const noexcept { return path_; }

 private:
  [[nodiscard]] double integrate(double u0, double u1) const;

  Path path_;
  std::vector<double> knots_;       // parameter at each cell boundary
  std::vector<double> cumulative_;  // arc length at each cell boundary
};

/// ∫ |p'(u)| du over [u0, u1] by Gauss–Legendre quadrature with 16 nodes (exact for degree 31).
[[nodiscard]] double gauss_legendre_length(const Path& path, double u0, double u1);
/// The same on one segment's own parameter, unclamped: beyond [0, 1] the polynomial continues.
[[nodiscard]] double gauss_legendre_length(const PolynomialSegment& segment, double u0, double u1);

}  // namespace formation
