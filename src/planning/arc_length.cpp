#include "formation/planning/arc_length.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace formation {

namespace {
// 16-point Gauss–Legendre nodes and weights on [−1, 1] (positive half; the rule is symmetric).
constexpr std::array<double, 8> kNodes{0.0950125098376374, 0.2816035507792589, 0.4580167776572274, 0.6178762444026438,
                                       0.7554044083550030, 0.8656312023878318, 0.9445750230732326, 0.9894009349916499};
constexpr std::array<double, 8> kWeights{0.1894506104550685, 0.1826034150449236, 0.1691565193950025,
                                         0.1495959888165767, 0.1246289712555339, 0.0951585116824928,
                                         0.0622535239386479, 0.0271524594117541};
}  // namespace

namespace {
// ∫ speed(u) du over [u0, u1] with the symmetric 2N-point rule whose positive half is `nodes` and `weights`.
template <std::size_t N, typename Speed>
double gauss_legendre(const std::array<double, N>& nodes, const std::array<double, N>& weights, const Speed& speed,
                      double u0, double u1) {
  const double half = 0.5 * (u1 - u0);
  const double mid = 0.5 * (u1 + u0);
  double sum = 0.0;
  for (std::size_t i = 0; i < N; ++i) {
    sum += weights[i] * (speed(mid - half * nodes[i]) + speed(mid + half * nodes[i]));
  }
  return sum * half;
}
}  // namespace

double gauss_legendre_length(const Path& path, double u0, double u1) {
  return gauss_legendre(kNodes, kWeights, [&](double u) { return path.tangent(u).norm(); }, u0, u1);
}

double gauss_legendre_length(const PolynomialSegment& segment, double u0, double u1) {
  return gauss_legendre(kNodes, kWeights, [&](double u) { return segment.derivative(u, 1).norm(); }, u0, u1);
}

ArcLengthTable::ArcLengthTable(const Path& path, int cells_per_segment) : path_(path) {
  if (cells_per_segment < 1) throw std::invalid_argument("cells_per_segment must be at least 1");
  const auto cells = static_cast<std::size_t>(cells_per_segment) * path.segment_count();
  knots_.reserve(cells + 1);
  cumulative_.reserve(cells + 1);
  knots_.push_back(0.0);
  cumulative_.push_back(0.0);
  for (std::size_t segment = 0; segment < path.segment_count(); ++segment) {
    for (int cell = 1; cell <= cells_per_segment; ++cell) {
      const double u = static_cast<double>(segment) + static_cast<double>(cell) / cells_per_segment;
      cumulative_.push_back(cumulative_.back() + gauss_legendre_length(path, knots_.back(), u));
      knots_.push_back(u);
    }
  }
}

double ArcLengthTable::integrate(double u0, double u1) const { return gauss_legendre_length(path_, u0, u1); }

double ArcLengthTable::arc_length_at(double u) const {
  const double clamped = std::clamp(u, 0.0, knots_.back());
  const auto upper = std::upper_bound(knots_.begin(), knots_.end(), clamped);
  const auto cell = static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, (upper - knots_.begin()) - 1));
  if (cell + 1 >= knots_.size()) return cumulative_.back();
  return cumulative_[cell] + integrate(knots_[cell], clamped);
}

double ArcLengthTable::parameter_at(double s) const {
  if (s <= 0.0) return 0.0;
  if (s >= length()) return knots_.back();
  const auto upper = std::upper_bound(cumulative_.begin(), cumulative_.end(), s);
  const auto cell = static_cast<std::size_t>((upper - cumulative_.begin()) - 1);
  double low = knots_[cell];
  double high = knots_[cell + 1];
  const double s_low = cumulative_[cell];
  const double cell_length = cumulative_[cell + 1] - s_low;
  double u = cell_length > 0.0 ? low + (high - low) * (s - s_low) / cell_length : low;
  // Newton on f(u) = s(u) − s, falling back to bisection whenever a step leaves the bracket. 1e-12 m, or
  // a few units in the last place of s on a path so long that 1e-12 m is below them (beyond about 1 km):
  // otherwise f would never get there, and every inversion would run all its iterations.
  const double tolerance = std::max(1e-12, 4.0 * (std::nextafter(s, 2.0 * s) - s));
  for (int iteration = 0; iteration < 60; ++iteration) {
    const double f = s_low + integrate(knots_[cell], u) - s;
    if (std::abs(f) < tolerance) break;
    if (f > 0.0)
      high = u;
    else
      low = u;
    const double slope = path_.tangent(u).norm();
    double next = slope > 0.0 ? u - f / slope : 0.5 * (low + high);
    if (!(next > low && next < high)) next = 0.5 * (low + high);
    if (high - low < 1e-15) break;
    u = next;
  }
  return u;
}

namespace {
// 4-point Gauss–Legendre nodes and weights on [−1, 1] (positive half).
constexpr std::array<double, 2> kShortNodes{0.3399810435848563, 0.8611363115940526};
constexpr std::array<double, 2> kShortWeights{0.6521451548625461, 0.3478548451374538};
// A warm step may span this fraction of its table cell's length.
constexpr double kMaxStepPerCell = 1.0 / 64.0;
}  // namespace

double ArcLengthCursor::restart(double s) {
  const double u = arc_.parameter_at(s);
  const auto upper = std::upper_bound(arc_.knots_.begin(), arc_.knots_.end(), u);
  cell_ = std::min(static_cast<std::size_t>(std::max<std::ptrdiff_t>(1, upper - arc_.knots_.begin()) - 1),
                   arc_.knots_.size() - 2);
  u_ = u;
  s_high_ = arc_.cumulative_[cell_];
  s_low_ = arc_.integrate(arc_.knots_[cell_], u);
  anchored_ = true;
  return u;
}

double ArcLengthCursor::parameter_at(double s) {
  if (s <= 0.0) return 0.0;
  if (s >= arc_.length()) return arc_.knots_.back();
  if (!anchored_) return restart(s);
  const std::vector<double>& cumulative = arc_.cumulative_;
  const std::vector<double>& knots = arc_.knots_;
  // (s_high_ − s) is exact while s is near s(u_): the residual keeps the digits of the short step.
  double behind = (s - s_high_) - s_low_;
  if (!(behind >= 0.0 && behind <= kMaxStepPerCell * (cumulative[cell_ + 1] - cumulative[cell_]))) return restart(s);
  if (s >= cumulative[cell_ + 1]) {
    while (cell_ + 2 < knots.size() && s >= cumulative[cell_ + 1]) ++cell_;
    u_ = knots[cell_];
    s_high_ = cumulative[cell_];
    s_low_ = 0.0;
    behind = s - s_high_;
    if (behind > kMaxStepPerCell * (cumulative[cell_ + 1] - cumulative[cell_])) return restart(s);
  }
  // The cell lies on one segment: its polynomial directly, without locating u again at every node.
  const auto segment_index = static_cast<std::size_t>(knots[cell_]);
  const PolynomialSegment& segment = arc_.path_.segments()[std::min(segment_index, arc_.path_.segment_count() - 1)];
  const double origin = static_cast<double>(segment_index);
  const auto speed_at = [&](double u) { return segment.derivative(u - origin, 1).norm(); };
  const auto short_length = [&](double u) { return gauss_legendre(kShortNodes, kShortWeights, speed_at, u_, u); };
  double low = u_;
  double high = knots[cell_ + 1];
  // A third-order start from the series of u(s) at u_ (σ = |p'|, σ_u and σ_uu its rates in u),
  // u ≈ u_ + Δ/σ − σ_u·Δ²/(2σ³) + (3σ_u² − σ·σ_uu)·Δ³/(6σ⁵), leaves an error of order Δ⁴: a step of a
  // plan's sample then mostly meets the tolerance at its first evaluation.
  const Eigen::Vector2d d1 = segment.derivative(u_ - origin, 1);
  const double speed = d1.norm();
  double u = 0.5 * (low + high);
  if (speed > 0.0) {
    const Eigen::Vector2d d2 = segment.derivative(u_ - origin, 2);
    const double rate = d1.dot(d2) / speed;
    const double curve = (d2.squaredNorm() + d1.dot(segment.derivative(u_ - origin, 3)) - rate * rate) / speed;
    const double first = behind / speed;
    u = std::clamp(u_ + first - 0.5 * rate * first * first / speed +
                       (3.0 * rate * rate - speed * curve) * first * first * first / (6.0 * speed * speed),
                   low, high);
  }
  // 1e-12 m, or what one unit in the last place of u moves along a long segment (1e-11 m on 10⁵ m):
  // nothing finer can be reached.
  const double resolution = std::nextafter(high, 2.0 * high + 1.0) - high;
  const double tolerance = std::max(1e-12, 4.0 * speed * resolution);
  double step = 0.0;  // s(u) − s(u_)
  double evaluated = u_;
  // Newton on f(u) = s(u) − s, kept inside the bracket by bisection as the table's inversion is.
  for (int iteration = 0; iteration < 60; ++iteration) {
    step = short_length(u);
    evaluated = u;
    const double f = (s_high_ - s) + (s_low_ + step);
    if (std::abs(f) < tolerance) break;
    if (f > 0.0)
      high = u;
    else
      low = u;
    const double slope = speed_at(u);
    double next = slope > 0.0 ? u - f / slope : 0.5 * (low + high);
    if (!(next > low && next < high)) next = 0.5 * (low + high);
    if (high - low <= 2.0 * resolution) break;
    u = next;
  }
  if (evaluated != u) step = short_length(u);
  // s(u) = s_high_ + (s_low_ + step), summed without losing the low part (Knuth's two-sum).
  const double low_part = s_low_ + step;
  const double sum = s_high_ + low_part;
  const double virtual_low = sum - s_high_;
  s_low_ = (s_high_ - (sum - virtual_low)) + (low_part - virtual_low);
  s_high_ = sum;
  u_ = u;
  return u;
}

ArcLengthSpline::ArcLengthSpline(const ArcLengthTable& arc) : arc_(arc) {
  // Beyond about 16 km, 1e-11 m is below a few units in the last place of s itself.
  const double length = arc.length();
  tolerance_ = std::max(kTolerance, 4.0 * (std::nextafter(length, 2.0 * length + 1.0) - length));
  const std::size_t cells = arc.knots_.size() - 1;
  pieces_.reserve(cells);
  starts_.reserve(cells + 1);
  for (std::size_t cell = 0; cell < cells; ++cell) {
    fit(cell, arc.knots_[cell], arc.cumulative_[cell], arc.knots_[cell + 1], arc.cumulative_[cell + 1], kMaxHalvings);
  }
  starts_.push_back(length);
}

void ArcLengthSpline::fit(std::size_t cell, double u0, double s0, double u1, double s1, int halvings) {
  // The cell lies on one segment: its own polynomial at both ends, also where the next segment's speed differs.
  const Path& path = arc_.path_;
  const auto segment_index = std::min(static_cast<std::size_t>(arc_.knots_[cell]), path.segment_count() - 1);
  const PolynomialSegment& segment = path.segments()[segment_index];
  const double origin = static_cast<double>(segment_index);
  const double span = s1 - s0;
  // u and its first three derivatives in τ = (s − s0)/span at a knot, from du/ds = 1/σ, d²u/ds² = −σ_u/σ³ and
  // d³u/ds³ = (3σ_u² − σ·σ_uu)/σ⁵ (σ = |p'|, σ_u and σ_uu its rates in u).
  const auto jet = [&](double u) {
    const Eigen::Vector2d d1 = segment.derivative(u - origin, 1);
    const Eigen::Vector2d d2 = segment.derivative(u - origin, 2);
    const Eigen::Vector2d d3 = segment.derivative(u - origin, 3);
    const double speed = d1.norm();
    const double rate = d1.dot(d2) / speed;
    const double curve = (d2.squaredNorm() + d1.dot(d3) - rate * rate) / speed;
    const double speed3 = speed * speed * speed;
    return std::array<double, 4>{u, span / speed, -span * span * rate / speed3,
                                 span * span * span * (3.0 * rate * rate - speed * curve) / (speed3 * speed * speed)};
  };
  const std::array<double, 4> a = jet(u0);
  const std::array<double, 4> b = jet(u1);
  Piece piece;
  piece.scale = 1.0 / span;
  // The septic through both ends' jets: c0…c3 from the start's, c4…c7 from what they leave of the end's.
  auto& c = piece.coefficients;
  c[0] = a[0];
  c[1] = a[1];
  c[2] = 0.5 * a[2];
  c[3] = a[3] / 6.0;
  const double r0 = (b[0] - a[0]) - c[1] - c[2] - c[3];
  const double r1 = b[1] - c[1] - 2.0 * c[2] - 3.0 * c[3];
  const double r2 = b[2] - 2.0 * c[2] - 6.0 * c[3];
  const double r3 = b[3] - 6.0 * c[3];
  c[4] = 35.0 * r0 - 15.0 * r1 + 2.5 * r2 - r3 / 6.0;
  c[5] = -84.0 * r0 + 39.0 * r1 - 7.0 * r2 + 0.5 * r3;
  c[6] = 70.0 * r0 - 34.0 * r1 + 6.5 * r2 - 0.5 * r3;
  c[7] = -20.0 * r0 + 10.0 * r1 - 2.0 * r2 + r3 / 6.0;
  const bool finite = span > 0.0 && std::isfinite(a[1] + a[2] + a[3] + b[1] + b[2] + b[3]);
  // Checked at the middle, where the interpolant's error τ⁴(1 − τ)⁴·u⁽⁸⁾/8! peaks, and at the quarters (where
  // u⁽⁸⁾ is far from constant, as near a point where |p'| vanishes), against the exact arc length there as
  // the table's inversion sees it.
  const auto arc_length = [&](double u) { return arc_.cumulative_[cell] + arc_.integrate(arc_.knots_[cell], u); };
  const double u_mid = 0.5 * (u0 + u1);
  const double s_mid = arc_length(u_mid);
  bool close = finite;
  for (const double at : {0.5, 0.25, 0.75}) {
    if (!close) break;
    const double u = u0 + at * (u1 - u0);
    const double s = at == 0.5 ? s_mid : arc_length(u);
    const double error = std::abs(evaluate(piece, (s - s0) * piece.scale) - u);
    close = error * segment.derivative(u - origin, 1).norm() <= tolerance_;
  }
  if (!close && finite && halvings > 0) {
    fit(cell, u0, s0, u_mid, s_mid, halvings - 1);
    fit(cell, u_mid, s_mid, u1, s1, halvings - 1);
    return;
  }
  piece.exact = !close;
  pieces_.push_back(piece);
  starts_.push_back(s0);
}

double ArcLengthSpline::parameter_at(double s, std::size_t& hint) const {
  if (s <= 0.0) return 0.0;
  if (s >= arc_.length()) return arc_.knots_.back();
  const std::size_t count = pieces_.size();
  std::size_t i = hint < count ? hint : 0;
  if (!(s >= starts_[i] && s < starts_[i + 1])) {
    if (i + 1 < count && s >= starts_[i + 1] && s < starts_[i + 2]) {
      ++i;
    } else {
      const auto upper = std::upper_bound(starts_.begin(), starts_.end(), s);
      i = std::min(static_cast<std::size_t>(std::max<std::ptrdiff_t>(1, upper - starts_.begin()) - 1), count - 1);
    }
  }
  hint = i;
  const Piece& piece = pieces_[i];
  if (piece.exact) return arc_.parameter_at(s);
  return evaluate(piece, (s - starts_[i]) * piece.scale);
}


}  // namespace formation
