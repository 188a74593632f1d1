#include "formation/localization/uwb.hpp"

#include <array>

#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>

#include "formation/core/validation.hpp"
#include "localization/uwb_kernel.hpp"

namespace formation {

namespace {

// Anchors whose RMS distance from their best-fit horizontal line is below this fraction of their spread
// along it fix the position so poorly (and, exactly on the line, only up to a mirror image) that the
// configuration is refused.
constexpr double kCollinearTolerance = 1e-3;

constexpr EnumName<bool> kBoolNames[]{{false, "false"}, {true, "true"}};

void require_open_unit(const std::string& field, double value) {
  require_finite(field, value);
  if (!(value > 0.0 && value < 1.0)) {
    throw ParameterError(field, format_value(value) + " must be within (0, 1)");
  }
}

std::string format_point(const Eigen::Vector3d& p) {
  return "(" + format_value(p.x()) + ", " + format_value(p.y()) + ", " + format_value(p.z()) + ")";
}

// Whether λmin/λmax ≥ r > 0 for a symmetric 2×2 matrix, in closed form: with q = λmin/λmax,
// det/tr² = q/(1 + q)², increasing on (0, 1], so no eigenvalue is needed. The entries are divided by the
// trace first so that no product overflows. False when not positive definite or not finite.
bool conditioned_at_least(const Eigen::Matrix2d& m, double r) {
  const double trace = m(0, 0) + m(1, 1);
  if (!(trace > 0.0) || !std::isfinite(trace)) return false;
  const double scale = 1.0 / trace;
  const double a = m(0, 0) * scale;
  const double b = m(1, 0) * scale;
  const double c = m(1, 1) * scale;
  return a * c - b * b >= r / ((1.0 + r) * (1.0 + r));
}

// m⁻¹b for a symmetric positive definite 2×2 m (the caller has checked its conditioning), by Cramer's rule.
Eigen::Vector2d solve_2x2(const Eigen::Matrix2d& m, const Eigen::Vector2d& b) {
  const double inverse_det = 1.0 / (m(0, 0) * m(1, 1) - m(1, 0) * m(1, 0));
  return inverse_det * Eigen::Vector2d(m(1, 1) * b.x() - m(1, 0) * b.y(), m(0, 0) * b.y() - m(1, 0) * b.x());
}

// A range that the estimator can use, with its anchor in coordinates centred on the anchors' centroid
// so that the normal equations stay well scaled far from the world origin.
struct UsableRange {
  Eigen::Vector2d anchor_xy;
  double dz;  // tag height − anchor height
  double range;
};

struct RangeSet {
  std::vector<UsableRange> ranges;
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();  // world position of the centred frame's origin
};

// Keeps the ranges that can enter the solution; an empty set when tag_height is not finite.
RangeSet usable_ranges(std::span<const Eigen::Vector3d> anchors, std::span<const RangeMeasurement> ranges,
                       double tag_height) {
  RangeSet set;
  if (!std::isfinite(tag_height)) return set;
  set.ranges.reserve(ranges.size());
  for (const RangeMeasurement& m : ranges) {
    if (m.anchor >= anchors.size() || !std::isfinite(m.range_m) || m.range_m < 0.0) continue;
    const Eigen::Vector3d& a = anchors[m.anchor];
    if (!a.allFinite()) continue;
    set.ranges.push_back({a.head<2>(), tag_height - a.z(), m.range_m});
  }
  if (set.ranges.empty()) return set;
  for (const UsableRange& r : set.ranges) set.origin += r.anchor_xy;
  set.origin /= static_cast<double>(set.ranges.size());
  for (UsableRange& r : set.ranges) r.anchor_xy -= set.origin;
  return set;
}

// Least squares on the squared horizontal ranges differenced against their mean (section 2.2):
// 2(a_i − ā)ᵀp = |a_i|² − mean|a|² − (h_i² − mean h²), linear in p.
std::optional<Eigen::Vector2d> linear_guess(const std::vector<UsableRange>& set, double min_rcond) {
  if (set.size() < 3) return std::nullopt;
  // Noise can make a range shorter than the height difference; the guess then takes h = 0.
  const auto horizontal_sq = [](const UsableRange& r) { return std::max(r.range * r.range - r.dz * r.dz, 0.0); };
  const double n = static_cast<double>(set.size());
  Eigen::Vector2d mean_a = Eigen::Vector2d::Zero();
  double mean_a2 = 0.0;
  double mean_h2 = 0.0;
  for (const UsableRange& r : set) {
    mean_a += r.anchor_xy / n;
    mean_a2 += r.anchor_xy.squaredNorm() / n;
    mean_h2 += horizontal_sq(r) / n;
  }
  Eigen::Matrix2d normal = Eigen::Matrix2d::Zero();
  Eigen::Vector2d rhs = Eigen::Vector2d::Zero();
  for (const UsableRange& r : set) {
    const Eigen::Vector2d row = 2.0 * (r.anchor_xy - mean_a);
    const double b = (r.anchor_xy.squaredNorm() - mean_a2) - (horizontal_sq(r) - mean_h2);
    normal += row * row.transpose();
    rhs += row * b;
  }
  if (!conditioned_at_least(normal, min_rcond)) return std::nullopt;
  const Eigen::Vector2d p = solve_2x2(normal, rhs);
  if (!p.allFinite()) return std::nullopt;
  return p;
}

// The normal equations of the range residuals at a point.
struct Residuals {
  double cost = 0.0;                                   // Σ e², e = measured − predicted range
  Eigen::Matrix2d normal = Eigen::Matrix2d::Zero();    // JᵀJ, J = ∂(predicted range)/∂p
  Eigen::Vector2d gradient = Eigen::Vector2d::Zero();  // Jᵀe
};

struct Solution {
  UwbStatus status = UwbStatus::ok;
  Eigen::Vector2d p = Eigen::Vector2d::Zero();
  Residuals residuals;  // at p, with JᵀJ there
  int iterations = 0;
};

// Gauss–Newton with step halving: the GN step is a descent direction whenever JᵀJ is positive definite,
// so a step that does not lower the cost means the minimum is reached to rounding. Converged when a
// step is shorter than the tolerance, before it is taken: the halving stops there too, since any shorter
// step would end the iteration anyway, at most that far from where it stands. sets[k] (all of one size) from
// starts[k], in the lanes of uwb_kernel.cpp, which has the rules; one set is a batch of one.
void gauss_newton(std::span<const std::vector<UsableRange>* const> sets, std::span<const Eigen::Vector2d> starts,
                  const UwbEstimatorOptions& options, std::span<Solution> out) {
  const std::size_t count = sets.size();
  if (count == 0) return;
  const std::size_t ranges = sets[0]->size();
  // Inputs range-major ([j·count + k]), then the outputs, one array each; the thread's buffer, which keeps its
  // capacity, so that a fix allocates nothing once the largest batch has been seen.
  thread_local std::vector<double> buffer;
  buffer.resize((4 * ranges + 12) * count);
  double* next = buffer.data();
  const auto take = [&](std::size_t n) { return std::exchange(next, next + n); };
  uwb_kernel::Batch b;
  b.count = count;
  b.ranges = ranges;
  b.stride = count;
  double* ax = take(ranges * count);
  double* ay = take(ranges * count);
  double* dz = take(ranges * count);
  double* range = take(ranges * count);
  b.ax = ax;
  b.ay = ay;
  b.dz = dz;
  b.range = range;
  for (double** array : {&b.px, &b.py, &b.cost, &b.jxx, &b.jxy, &b.jyy, &b.gx, &b.gy, &b.status, &b.iterations}) {
    *array = take(count);
  }
  for (std::size_t k = 0; k < count; ++k) {
    for (std::size_t j = 0; j < ranges; ++j) {
      const UsableRange& r = (*sets[k])[j];
      ax[j * count + k] = r.anchor_xy.x();
      ay[j * count + k] = r.anchor_xy.y();
      dz[j * count + k] = r.dz;
      range[j * count + k] = r.range;
    }
    b.px[k] = starts[k].x();
    b.py[k] = starts[k].y();
  }
  const double r = options.min_reciprocal_condition;
  uwb_kernel::gauss_newton(b, {options.max_iterations, options.step_tolerance, r / ((1.0 + r) * (1.0 + r))});
  for (std::size_t k = 0; k < count; ++k) {
    Solution& s = out[k];
    s.status = b.status[k] == uwb_kernel::kOk           ? UwbStatus::ok
               : b.status[k] == uwb_kernel::kDegenerate ? UwbStatus::degenerate_geometry
                                                        : UwbStatus::not_converged;
    s.p = {b.px[k], b.py[k]};
    s.residuals.cost = b.cost[k];
    s.residuals.normal << b.jxx[k], b.jxy[k], b.jxy[k], b.jyy[k];
    s.residuals.gradient = {b.gx[k], b.gy[k]};
    s.iterations = static_cast<int>(b.iterations[k]);
  }
}

Solution gauss_newton(const std::vector<UsableRange>& set, const Eigen::Vector2d& start,
                      const UwbEstimatorOptions& options) {
  const std::vector<UsableRange>* const sets[] = {&set};
  Solution s;
  gauss_newton(sets, std::span(&start, 1), options, std::span(&s, 1));
  return s;
}

// A solve without a linear guess: the geometry is degenerate and p is NaN.
Solution unguessed() {
  Solution none;
  none.status = UwbStatus::degenerate_geometry;
  none.p.setConstant(std::numeric_limits<double>::quiet_NaN());
  return none;
}

// The iterate of a degenerate solve can be anywhere along the weak direction; the guess is bounded.
void settle(Solution& s, const Eigen::Vector2d& guess) {
  if (s.status == UwbStatus::degenerate_geometry) s.p = guess;
}

// The linear guess refined by Gauss–Newton.
Solution solve(const std::vector<UsableRange>& set, const UwbEstimatorOptions& options) {
  const std::optional<Eigen::Vector2d> guess = linear_guess(set, options.min_reciprocal_condition);
  if (!guess) return unguessed();
  Solution s = gauss_newton(set, *guess, options);
  settle(s, *guess);
  return s;
}

// Leave-one-out: the range whose removal gives the lowest residual cost among the solvable subsets.
// Re-solving each subset, rather than ranking the residuals of the contaminated fit, still finds the
// outlier when it is the only range constraining one direction and has pulled the fit metres away.
// Each subset is solved from its own linear guess and from the current fit, keeping the better: either
// start alone can land in the wrong basin (a far contaminated fit, a mirror of nearly collinear anchors).
struct RemovalSearch {
  std::optional<std::size_t> index;  // empty when no removal is possible or the outlier is ambiguous
  Solution solution;                 // the fit without `index`
  int iterations = 0;                // Gauss–Newton iterations spent on every candidate
};

RemovalSearch best_removal(const std::vector<UsableRange>& set, const Eigen::Vector2d& start, double sigma,
                           const UwbEstimatorOptions& options) {
  RemovalSearch search;
  int consistent = 0;
  const double threshold = chi_square_quantile(options.outlier_confidence, static_cast<int>(set.size()) - 3);
  for (std::size_t i = 0; i < set.size(); ++i) {
    std::vector<UsableRange> reduced = set;
    reduced.erase(reduced.begin() + static_cast<std::ptrdiff_t>(i));
    Solution candidate = solve(reduced, options);
    search.iterations += candidate.iterations;
    if (candidate.status == UwbStatus::degenerate_geometry) continue;
    Solution from_fit = gauss_newton(reduced, start, options);
    search.iterations += from_fit.iterations;
    if (from_fit.status == UwbStatus::ok &&
        (candidate.status != UwbStatus::ok || from_fit.residuals.cost < candidate.residuals.cost)) {
      candidate = std::move(from_fit);
    }
    if (candidate.status != UwbStatus::ok) continue;
    if (candidate.residuals.cost / (sigma * sigma) <= threshold) ++consistent;
    if (!search.index || candidate.residuals.cost < search.solution.residuals.cost) {
      search.index = i;
      search.solution = std::move(candidate);
    }
  }
  // Two subsets that both fit mean the ranges cannot tell which one is the outlier (typical with 4
  // ranges): keep them all and let the widened covariance say so, rather than guess.
  if (consistent > 1) search.index.reset();
  return search;
}

// Upper tail Q(x) of χ² with integer k dof, in closed form (Abramowitz & Stegun 26.4.4–26.4.5).
double chi_square_survival(double x, int k) {
  if (x <= 0.0) return 1.0;
  double q = 0.0;
  if (k % 2 == 0) {
    double term = std::exp(-0.5 * x);
    for (int j = 0; j < k / 2; ++j) {
      q += term;
      term *= 0.5 * x / (j + 1);
    }
  } else {
    q = std::erfc(std::sqrt(0.5 * x));
    double term = std::sqrt(2.0 * x / std::numbers::pi) * std::exp(-0.5 * x);
    for (int j = 1; j <= (k - 1) / 2; ++j) {
      q += term;
      term *= x / (2 * j + 1);
    }
  }
  return q;
}

Eigen::Vector2d anchor_centroid(std::span<const Eigen::Vector3d> anchors) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  int count = 0;
  for (const Eigen::Vector3d& a : anchors) {
    if (!a.allFinite()) continue;
    sum += a.head<2>();
    ++count;
  }
  return count > 0 ? Eigen::Vector2d(sum / count) : Eigen::Vector2d::Zero();
}

}  // namespace

const std::vector<Key<UwbParams>>& UwbParams::keys() {
  using P = UwbParams;
  static const std::vector<Key<P>> keys{
      list_key<P>("anchors", "m", "fixed anchors [x, y, z]; at least 3, not all on one line", kMaxAnchors,
                  "x, y, z in " + kCoordinate.text() + " m", &P::anchors),
      real_key<P>("tag_height", "m", "height of every robot's tag", bounds(-1e4, 1e4), &P::tag_height),
      real_key<P>("range_noise_std", "m", "sigma of the Gaussian range noise", kStdDev, &P::range_noise_std),
      // At most one fix per control step: checked with sim.dt by Scenario::validate.
      real_key<P>("rate", "Hz",
                  "ranging rate (robots broadcast their state to their followers at control.broadcast_rate)",
                  positive(0.1, 1000.0, "at most 1/sim.dt"), &P::rate),
      real_key<P>("loss_probability", "", "chance that a range is lost", within(0.0, 1.0, true), &P::loss_probability),
      real_key<P>("outlier_probability", "", "chance that a range carries an NLOS bias", within(0.0, 1.0, true),
                  &P::outlier_probability),
      real_key<P>("outlier_magnitude", "m", "an outlier adds a bias uniform in (0, this], or exponential of this mean",
                  positive(1e-9, 1e4), &P::outlier_magnitude),
      real_key<P>("max_range", "m", "anchors farther than this give no range", positive(1e-3, 1e7), &P::max_range),
      choice_key<P, UwbSchedule>("schedule", "simulated ranging: every anchor per tick, or one anchor per tick",
                                 std::span<const EnumName<UwbSchedule>>(kUwbScheduleNames), &P::schedule),
      choice_key<P, OutlierDistribution>("outlier_distribution", "an outlier's extra length: uniform or exponential",
                                         std::span<const EnumName<OutlierDistribution>>(kOutlierDistributionNames),
                                         &P::outlier_distribution),
      list_key<P>("anchor_bias", "m", "simulated constant range bias of each anchor, in anchor order", kMaxAnchors,
                  "one number per anchor in " + kOffset.text() + " m", &P::anchor_bias),
      list_key<P>("tags", "m", "tags [x, y, z] on the body (x forward, z above the floor); [] is one at the centre",
                  kMaxTags, "x, y, z in " + kOffset.text() + " m", &P::tags),
      choice_key<P, bool>("estimate_bias", "ekf.update ranges: estimate a range bias per tag and anchor",
                          std::span<const EnumName<bool>>(kBoolNames), &P::estimate_bias),
      real_key<P>("bias_prior_std", "m", "prior sigma of each range bias around 0", kStdDev, &P::bias_prior_std),
      real_key<P>("bias_walk_std", "m/s^0.5", "random walk of each range bias", kNoise, &P::bias_walk_std),
  };
  return keys;
}

std::vector<Eigen::Vector3d> UwbParams::body_tags() const {
  if (tags.empty()) return {Eigen::Vector3d(0.0, 0.0, tag_height)};
  return tags;
}

std::string to_string(UwbSchedule schedule) {
  return enum_name(std::span<const EnumName<UwbSchedule>>(kUwbScheduleNames), schedule);
}

std::string to_string(OutlierDistribution distribution) {
  return enum_name(std::span<const EnumName<OutlierDistribution>>(kOutlierDistributionNames), distribution);
}

void UwbParams::validate(const std::string& prefix) const {
  if (!anchor_bias.empty() && anchor_bias.size() != anchors.size()) {
    throw ParameterError(join_key(prefix, "anchor_bias"), std::to_string(anchor_bias.size()) + " biases for " +
                                                              std::to_string(anchors.size()) +
                                                              " anchors: give one per anchor, or none");
  }
  for (std::size_t i = 0; i < tags.size(); ++i) {
    if (!tags[i].allFinite() || tags[i].minCoeff() < kOffset.min || tags[i].maxCoeff() > kOffset.max) {
      throw ParameterError(join_key(prefix, "tags") + "[" + std::to_string(i) + "]",
                           format_point(tags[i]) + " is not a point within " + kOffset.text() + " m");
    }
  }
  const std::string key = join_key(prefix, "anchors");
  if (anchors.size() < 3) {
    throw ParameterError(key,
                         std::to_string(anchors.size()) + " anchors given, at least 3 are needed to fix a position");
  }
  for (std::size_t i = 0; i < anchors.size(); ++i) {
    if (!anchors[i].allFinite()) {
      throw ParameterError(key + "[" + std::to_string(i) + "]", format_point(anchors[i]) + " is not a finite point");
    }
    if (anchors[i].minCoeff() < kCoordinate.min || anchors[i].maxCoeff() > kCoordinate.max) {
      throw ParameterError(key + "[" + std::to_string(i) + "]",
                           format_point(anchors[i]) + " has a coordinate beyond " + kCoordinate.text() + " m");
    }
  }
  Eigen::MatrixX2d xy(static_cast<Eigen::Index>(anchors.size()), 2);
  for (std::size_t i = 0; i < anchors.size(); ++i) xy.row(static_cast<Eigen::Index>(i)) = anchors[i].head<2>();
  xy.rowwise() -= xy.colwise().mean();
  // Singular values of the centred coordinates over √n: RMS spread along and across the best-fit line.
  const Eigen::Vector2d spread =
      Eigen::JacobiSVD<Eigen::MatrixX2d>(xy).singularValues() / std::sqrt(static_cast<double>(anchors.size()));
  if (!(spread(1) > kCollinearTolerance * spread(0))) {
    throw ParameterError(key, "all " + std::to_string(anchors.size()) +
                                  " anchors lie on one line in the horizontal plane (RMS distance from it " +
                                  format_value(spread(1)) + " m, spread along it " + format_value(spread(0)) +
                                  " m, the distance must exceed " + format_value(kCollinearTolerance) +
                                  " of the spread); the position would be ambiguous");
  }
  validate_keys(*this, prefix, keys());
}

void UwbEstimatorOptions::validate(const std::string& prefix) const {
  const std::string iterations_key = join_key(prefix, "max_iterations");
  if (max_iterations < 1) {
    throw ParameterError(iterations_key, std::to_string(max_iterations) + " must be at least 1");
  }
  require_positive(join_key(prefix, "step_tolerance"), step_tolerance);
  require_open_unit(join_key(prefix, "min_reciprocal_condition"), min_reciprocal_condition);
  require_open_unit(join_key(prefix, "outlier_confidence"), outlier_confidence);
}

UwbRanger::UwbRanger(UwbParams params, std::uint64_t seed) : params_(std::move(params)), rng_(seed) {
  params_.validate("uwb");
}

std::vector<RangeMeasurement> UwbRanger::measure(const Eigen::Vector2d& tag_xy, std::span<const bool> anchor_alive) {
  return measure_tag({tag_xy.x(), tag_xy.y(), params_.tag_height}, 0, anchor_alive);
}

std::pair<std::size_t, std::size_t> UwbRanger::scheduled(std::size_t tag_index) const {
  const std::size_t n = params_.anchors.size();
  if (params_.schedule != UwbSchedule::round_robin) return {0, n};
  const std::size_t first = tag_index < next_anchor_.size() ? next_anchor_[tag_index] : 0;
  return {first, std::min(first + 1, n)};
}

std::vector<RangeMeasurement> UwbRanger::measure_tag(const Eigen::Vector3d& tag, std::size_t tag_index,
                                                     std::span<const bool> anchor_alive) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  const std::size_t n = params_.anchors.size();
  std::vector<double> distances(n, 0.0);
  std::vector<UwbDraws> draws(n);
  const auto [first, end] = scheduled(tag_index);
  for (std::size_t i = first; i < end; ++i) {
    // All four draws happen for every anchor so that the stream does not depend on which ranges survive
    // (a braced list is evaluated in order).
    draws[i] = UwbDraws{uniform(rng_), normal(rng_), uniform(rng_), uniform(rng_)};
    distances[i] = (tag - params_.anchors[i]).norm();
  }
  std::vector<RangeMeasurement> out;
  out.reserve(n);
  measure_tag(tag_index, anchor_alive, distances, draws, out);
  return out;
}

void UwbRanger::measure_tag(std::size_t tag_index, std::span<const bool> anchor_alive,
                            std::span<const double> distances, std::span<const UwbDraws> draws,
                            std::vector<RangeMeasurement>& out) {
  const auto [first, end] = scheduled(tag_index);
  // Round robin: one anchor per call, the next one each call of the same tag.
  if (params_.schedule == UwbSchedule::round_robin && end > first) {
    if (next_anchor_.size() <= tag_index) next_anchor_.resize(tag_index + 1, 0);
    next_anchor_[tag_index] = end % params_.anchors.size();
  }
  for (std::size_t i = first; i < std::min({end, distances.size(), draws.size()}); ++i) {
    const UwbDraws& draw = draws[i];
    const bool alive = i >= anchor_alive.size() || anchor_alive[i];
    const double distance = distances[i];
    if (!alive || draw.loss < params_.loss_probability || !(distance <= params_.max_range)) continue;
    // 1 − U[0, 1) lies in (0, 1], so the NLOS bias is strictly positive as specified.
    const double outlier = params_.outlier_distribution == OutlierDistribution::uniform
                               ? params_.outlier_magnitude * (1.0 - draw.magnitude)
                               : -params_.outlier_magnitude * std::log(1.0 - draw.magnitude);
    const double bias = draw.outlier < params_.outlier_probability ? outlier : 0.0;
    const double constant = params_.anchor_bias.empty() ? 0.0 : params_.anchor_bias[i];
    const double noise = params_.range_noise_std * draw.noise;
    out.push_back({i, std::max(distance + noise + bias + constant, 0.0), tag_index});
  }
}

bool UwbRanger::set_outlier_probability(double probability) noexcept {
  if (!(probability >= 0.0 && probability <= 1.0)) return false;
  params_.outlier_probability = probability;
  return true;
}

std::vector<RangeMeasurement> UwbRanger::measure(const Eigen::Vector2d& tag_xy) {
  return measure(tag_xy, std::span<const bool>{});
}

namespace {

double compute_chi_square_quantile(double probability, int dof) {
  if (!(probability > 0.0 && probability < 1.0) || dof < 1) return std::numeric_limits<double>::quiet_NaN();
  const double tail = 1.0 - probability;
  double lo = 0.0;
  double hi = std::max(2.0 * dof, 1.0);
  while (chi_square_survival(hi, dof) > tail) hi *= 2.0;
  // The survival function is monotone, so bisection converges to the last representable digit.
  for (int i = 0; i < 200 && hi - lo > 1e-14 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (chi_square_survival(mid, dof) > tail ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

double chi_square_quantile(double probability, int dof) {
  // Every fix asks for one of a few quantiles, each a bisection of ~50 survival functions: the last ones
  // asked are kept, per thread (the simulator fixes robots in parallel).
  struct Entry {
    double probability{0.0};
    int dof{0};
    double value{0.0};
  };
  thread_local std::array<Entry, 8> cache{};
  thread_local std::size_t next = 0;
  for (const Entry& entry : cache) {
    if (entry.dof == dof && dof >= 1 && entry.probability == probability) return entry.value;
  }
  const double value = compute_chi_square_quantile(probability, dof);
  cache[next++ % cache.size()] = {probability, dof, value};
  return value;
}

std::optional<Eigen::Vector2d> linear_position_guess(std::span<const Eigen::Vector3d> anchors,
                                                     std::span<const RangeMeasurement> ranges, double tag_height,
                                                     const UwbEstimatorOptions& options) {
  const RangeSet set = usable_ranges(anchors, ranges, tag_height);
  const std::optional<Eigen::Vector2d> p = linear_guess(set.ranges, options.min_reciprocal_condition);
  if (!p) return std::nullopt;
  return Eigen::Vector2d(*p + set.origin);
}

std::string to_string(UwbStatus status) { return enum_name<UwbStatus>(kUwbStatusNames, status); }

UwbFix uwb_fix(const UwbParams& uwb, std::span<const RangeMeasurement> ranges) {
  return estimate_position(uwb.anchors, ranges, uwb.tag_height, uwb.range_noise_std);
}

namespace {

// estimate_position before its solve: the placeholder fix, the usable ranges and whether there are enough.
bool prepare(std::span<const Eigen::Vector3d> anchors, std::span<const RangeMeasurement> ranges, double tag_height,
             double range_noise_std, UwbFix& fix, RangeSet& set) {
  fix = UwbFix{};
  fix.position = anchor_centroid(anchors);
  if (!(range_noise_std > 0.0) || !std::isfinite(range_noise_std)) return false;
  set = usable_ranges(anchors, ranges, tag_height);
  fix.ranges_used = set.ranges.size();
  return set.ranges.size() >= 3;
}

// estimate_position after its first solve `s`: the outlier search and the covariance.
void finish(UwbFix& fix, RangeSet& set, Solution s, double range_noise_std, const UwbEstimatorOptions& options) {
  const double variance = range_noise_std * range_noise_std;
  fix.iterations = s.iterations;
  if (s.status == UwbStatus::degenerate_geometry) {
    fix.status = s.status;
    // Collinear anchors leave no guess at all; the centroid placeholder then stays.
    if (s.p.allFinite()) fix.position = s.p + set.origin;
    return;
  }
  double chi2 = 0.0;
  double threshold = 0.0;
  while (true) {
    chi2 = s.residuals.cost / variance;
    threshold = chi_square_quantile(options.outlier_confidence, static_cast<int>(set.ranges.size()) - 2);
    if (!(chi2 > threshold) || !options.reject_outliers || set.ranges.size() < 4) break;
    RemovalSearch removal = best_removal(set.ranges, s.p, range_noise_std, options);
    fix.iterations += removal.iterations;
    if (!removal.index) break;
    set.ranges.erase(set.ranges.begin() + static_cast<std::ptrdiff_t>(*removal.index));
    s = std::move(removal.solution);
    ++fix.rejected;
    fix.ranges_used = set.ranges.size();
  }

  Eigen::Matrix2d covariance = variance * s.residuals.normal.inverse();
  // A residual still inconsistent with σ means σ understates the error: widen by the variance factor.
  if (chi2 > threshold) covariance *= chi2 / static_cast<double>(set.ranges.size() - 2);
  const Eigen::Vector2d position = s.p + set.origin;
  if (!position.allFinite() || !covariance.allFinite()) {
    fix.status = UwbStatus::not_converged;
    return;
  }
  fix.status = s.status;
  fix.position = position;
  fix.covariance = 0.5 * (covariance + covariance.transpose());
}

}  // namespace

UwbFix estimate_position(std::span<const Eigen::Vector3d> anchors, std::span<const RangeMeasurement> ranges,
                         double tag_height, double range_noise_std, const UwbEstimatorOptions& options) {
  UwbFix fix;
  RangeSet set;
  if (!prepare(anchors, ranges, tag_height, range_noise_std, fix, set)) return fix;
  finish(fix, set, solve(set.ranges, options), range_noise_std, options);
  return fix;
}

void estimate_positions(std::span<const Eigen::Vector3d> anchors,
                        std::span<const std::span<const RangeMeasurement>> ranges, double tag_height,
                        double range_noise_std, std::span<UwbFix> fixes, const UwbEstimatorOptions& options) {
  if (fixes.size() != ranges.size()) {
    throw std::invalid_argument("estimate_positions: arrays of one size (" + std::to_string(ranges.size()) +
                                " range sets, " + std::to_string(fixes.size()) + " fixes)");
  }
  std::vector<RangeSet> sets(ranges.size());
  std::vector<Eigen::Vector2d> guesses(ranges.size());
  std::vector<std::size_t> pending;
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    if (!prepare(anchors, ranges[i], tag_height, range_noise_std, fixes[i], sets[i])) continue;
    const std::optional<Eigen::Vector2d> guess = linear_guess(sets[i].ranges, options.min_reciprocal_condition);
    if (!guess) {
      finish(fixes[i], sets[i], unguessed(), range_noise_std, options);
      continue;
    }
    guesses[i] = *guess;
    pending.push_back(i);
  }
  // The lanes of one kernel call share their number of ranges.
  std::stable_sort(pending.begin(), pending.end(),
                   [&](std::size_t a, std::size_t b) { return sets[a].ranges.size() < sets[b].ranges.size(); });
  std::vector<const std::vector<UsableRange>*> group;
  std::vector<Eigen::Vector2d> starts;
  std::vector<Solution> solutions;
  for (std::size_t first = 0; first < pending.size();) {
    std::size_t end = first;
    const std::size_t size = sets[pending[first]].ranges.size();
    group.clear();
    starts.clear();
    for (; end < pending.size() && sets[pending[end]].ranges.size() == size; ++end) {
      group.push_back(&sets[pending[end]].ranges);
      starts.push_back(guesses[pending[end]]);
    }
    solutions.assign(group.size(), Solution{});
    gauss_newton(group, starts, options, solutions);
    for (std::size_t k = 0; k < group.size(); ++k) {
      const std::size_t i = pending[first + k];
      settle(solutions[k], guesses[i]);
      finish(fixes[i], sets[i], std::move(solutions[k]), range_noise_std, options);
    }
    first = end;
  }
}

void uwb_fixes(const UwbParams& uwb, std::span<const std::span<const RangeMeasurement>> ranges,
               std::span<UwbFix> fixes) {
  estimate_positions(uwb.anchors, ranges, uwb.tag_height, uwb.range_noise_std, fixes);
}

Eigen::Matrix2d position_crb(std::span<const Eigen::Vector3d> anchors, const Eigen::Vector2d& xy, double tag_height,
                             double range_noise_std) {
  Eigen::Matrix2d information = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector3d& a : anchors) {
    const Eigen::Vector3d diff(xy.x() - a.x(), xy.y() - a.y(), tag_height - a.z());
    const double d = diff.norm();
    if (!(d > 0.0)) continue;
    const Eigen::Vector2d u = diff.head<2>() / d;
    information += u * u.transpose();
  }
  information /= range_noise_std * range_noise_std;
  if (!conditioned_at_least(information, std::numeric_limits<double>::epsilon())) {
    return Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()).asDiagonal();
  }
  return information.inverse();
}

}  // namespace formation
