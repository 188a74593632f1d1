#pragma once
// Arc length of a path (paper eq 4) and its inverse, so that the pose at any distance s is known.

#include <array>
#include <cstddef>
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
  friend class ArcLengthSpline;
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

/// u(s) as a piecewise quintic Hermite interpolant in s, for a pass over many arc lengths that needs no
/// root finding per query (the polynomial fit of u(s) of Wang, Kearney and Atkinson, "Arc-length parameterized
/// spline curves for real-time simulation", Curves and Surfaces 2002). Its knots are placed in u, so that each
/// costs a quadrature rather than an inversion: the arc length at a knot is the table's (its cell's cumulative
/// length plus the 16-point rule over the rest), du/ds = 1/|p'| and d²u/ds² = −(p'·p'')/|p'|⁴ come from the
/// polynomial. Each table cell is halved until, at a piece's quarter points, the interpolant's u moves the point
/// by at most kTolerance (or 4 units in the last place of the path's length, beyond about 16 km) from the
/// exact u; a piece that does not get there in kMaxHalvings (a path whose speed |p'| vanishes) answers with the
/// table's exact inversion. Within 1e-9 m of ArcLengthTable::parameter_at's point (tests/planning/test_arc_length).
class ArcLengthSpline {
 public:
  static constexpr double kTolerance = 1e-11;  // m at the checked points; 1e-9 m is what is promised anywhere
  static constexpr int kMaxHalvings = 8;       // per table cell: at most 256 pieces in it

  explicit ArcLengthSpline(const ArcLengthTable& arc);
  ArcLengthSpline(ArcLengthTable&&) = delete;  // it keeps a reference

  /// u(s), clamped to [0, length()] as ArcLengthTable::parameter_at; `hint` is the piece the previous query
  /// found (start it at 0), so that queries in order cost no search.
  [[nodiscard]] double parameter_at(double s, std::size_t& hint) const;
  [[nodiscard]] double parameter_at(double s) const {
    std::size_t hint = 0;
    return parameter_at(s, hint);
  }

  [[nodiscard]] std::size_t pieces() const noexcept { return pieces_.size(); }
  [[nodiscard]] const ArcLengthTable& table() const noexcept { return arc_; }

 private:
  struct Piece {
    double scale{0.0};                   // 1 / its length in s
    std::array<double, 8> coefficients{};  // u(τ) = Σ c_k·τ^k, τ = (s − start)·scale ∈ [0, 1]
    bool exact{false};                   // the table's inversion instead
  };
  [[nodiscard]] static double evaluate(const Piece& piece, double tau) {
    const auto& c = piece.coefficients;
    return c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * (c[5] + tau * (c[6] + tau * c[7]))))));
  }
  // Appends the pieces of [u0, u1] (arc lengths s0, s1), halving it `halvings` more times at most.
  void fit(std::size_t cell, double u0, double s0, double u1, double s1, int halvings);

  const ArcLengthTable& arc_;
  std::vector<double> starts_;  // s at each piece's start, then the path's length
  std::vector<Piece> pieces_;
  double tolerance_{kTolerance};
};

/// ∫ |p'(u)| du over [u0, u1] by Gauss–Legendre quadrature with 16 nodes (exact for degree 31).
[[nodiscard]] double gauss_legendre_length(const Path& path, double u0, double u1);
/// The same on one segment's own parameter, unclamped: beyond [0, 1] the polynomial continues.
[[nodiscard]] double gauss_legendre_length(const PolynomialSegment& segment, double u0, double u1);

}  // namespace formation
