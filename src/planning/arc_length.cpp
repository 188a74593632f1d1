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
// ∫ speed(u) du over [u0, u1] with the 16-point rule.
template <typename Speed>
double gauss_legendre(const Speed& speed, double u0, double u1) {
  const double half = 0.5 * (u1 - u0);
  const double mid = 0.5 * (u1 + u0);
  double sum = 0.0;
  for (std::size_t i = 0; i < kNodes.size(); ++i) {
    sum += kWeights[i] * (speed(mid - half * kNodes[i]) + speed(mid + half * kNodes[i]));
  }
  return sum * half;
}
}  // namespace

double gauss_legendre_length(const Path& path, double u0, double u1) {
  return gauss_legendre([&](double u) { return path.tangent(u).norm(); }, u0, u1);
}

double gauss_legendre_length(const PolynomialSegment& segment, double u0, double u1) {
  return gauss_legendre([&](double u) { return segment.derivative(u, 1).norm(); }, u0, u1);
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
  // Newton on f(u) = s(u) − s, falling back to bisection whenever a step leaves the bracket.
  for (int iteration = 0; iteration < 60; ++iteration) {
    const double f = s_low + integrate(knots_[cell], u) - s;
    if (std::abs(f) < 1e-12) break;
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

}  // namespace formation
