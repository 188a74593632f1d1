#pragma once
// UWB ranging to fixed anchors and the position fix computed from the ranges (paper section 2.2;
// its results in section 3.2). The paper only says that anchors at known (x, y, z) locate the robot;
// here the ranging is simulated with noise, loss and NLOS-like outliers, and the position comes from a
// least-squares fix whose accuracy is checked against the Cramér–Rao bound.

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "formation/core/enum_names.hpp"
#include "formation/core/parameters.hpp"

namespace formation {

/// The most UWB anchors an installation may have.
inline constexpr std::size_t kMaxAnchors = 64;
/// The most UWB tags one body may carry.
inline constexpr std::size_t kMaxTags = 8;

/// When the simulated tags range.
enum class UwbSchedule {
  rounds,       ///< every anchor at each tick of uwb.rate
  round_robin,  ///< one anchor per tick, in turn (two-way ranging to one anchor at a time)
};

/// The distribution of an NLOS outlier's extra length.
enum class OutlierDistribution {
  uniform,      ///< uniform in (0, outlier_magnitude]
  exponential,  ///< exponential with mean outlier_magnitude: the heavy positive tail of real ranges
};

[[nodiscard]] std::string to_string(UwbSchedule schedule);
[[nodiscard]] std::string to_string(OutlierDistribution distribution);

inline constexpr EnumName<UwbSchedule> kUwbScheduleNames[]{{UwbSchedule::rounds, "rounds"},
                                                           {UwbSchedule::round_robin, "round_robin"}};
inline constexpr EnumName<OutlierDistribution> kOutlierDistributionNames[]{
    {OutlierDistribution::uniform, "uniform"}, {OutlierDistribution::exponential, "exponential"}};

/// The UWB installation and its error model (paper section 2.2). SI units; every field has a default.
struct UwbParams {
  /// Anchor positions in the world frame [m]: four anchors 3 m high around the default scenario's area
  /// (its leader's path from (0, 0) to (100, 40) dips to y ≈ −44 m, its followers 10 m behind and aside).
  std::vector<Eigen::Vector3d> anchors{
      {-20.0, -65.0, 3.0}, {120.0, -65.0, 3.0}, {120.0, 55.0, 3.0}, {-20.0, 55.0, 3.0}};
  double tag_height = 0.3;           ///< [m] height of the robot's tag above the floor, known to the estimator
  double range_noise_std = 0.1;      ///< [m] standard deviation of the Gaussian range noise
  double rate = 10.0;                ///< [Hz] ranging rate; the simulator schedules measure() at this rate
  double loss_probability = 0.0;     ///< [0, 1) chance that one anchor's range is lost
  double outlier_probability = 0.0;  ///< [0, 1) chance that one range carries an NLOS bias
  double outlier_magnitude =
      2.0;                   ///< [m] an outlier adds a bias uniform in (0, magnitude], or exponential of this mean
  double max_range = 200.0;  ///< [m] anchors farther than this from the tag give no range
  UwbSchedule schedule = UwbSchedule::rounds;
  OutlierDistribution outlier_distribution = OutlierDistribution::uniform;
  /// [m] a constant added to every simulated range of each anchor (antenna delay); empty: none.
  std::vector<double> anchor_bias{};
  /// Tags on the body, (x, y) in the body frame [m] (x forward) and z their height above the floor [m].
  /// Empty: one tag at the centre at tag_height. Several need ekf.update: ranges to be fused.
  std::vector<Eigen::Vector3d> tags{};
  /// ekf.update ranges: estimate one range bias per tag and anchor (antenna delay, systematic NLOS
  /// offset) as states of the filter.
  bool estimate_bias = false;
  /// [m] prior standard deviation of each bias around 0: real two-way ranges run 0.1–0.3 m long.
  double bias_prior_std = 0.3;
  /// [m/√s] random walk of each bias: NLOS offsets change as the robot moves.
  double bias_walk_std = 0.0;

  /// The tags, the default one when `tags` is empty.
  [[nodiscard]] std::vector<Eigen::Vector3d> body_tags() const;

  static const std::vector<Key<UwbParams>>& keys();
  /// Throws ParameterError naming the dotted key ("uwb.anchors[2]", "uwb.range_noise_std"), the value
  /// and the limit. The anchors must fix a position: at least 3, not all on one horizontal line.
  void validate(const std::string& prefix = "uwb") const;
};

/// One range from the tag to the anchor with index `anchor` in UwbParams::anchors.
struct RangeMeasurement {
  std::size_t anchor = 0;
  double range_m = 0.0;  ///< [m] measured 3-D distance
  std::size_t tag = 0;   ///< index into UwbParams::body_tags()
};

/// The random draws behind one anchor's range: uniforms in [0, 1) deciding its loss, whether it is an
/// outlier and the outlier's magnitude, and a standard normal scaled by range_noise_std.
struct UwbDraws {
  double loss{1.0};
  double noise{0.0};
  double outlier{1.0};
  double magnitude{0.0};
};

/// Simulated UWB ranging (paper section 2.2). Deterministic for a seed: every anchor consumes the same
/// random draws whether or not its range is delivered, so losing one anchor leaves the others' noise
/// unchanged.
class UwbRanger {
 public:
  /// Validates `params` (throws ParameterError) and seeds the generator.
  UwbRanger(UwbParams params, std::uint64_t seed);

  /// Ranges from the tag at `tag_xy` (height params().tag_height) to the live anchors: true 3-D distance
  /// plus Gaussian noise, an outlier bias with outlier_probability, dropped with loss_probability or
  /// when the true distance exceeds max_range. A negative noisy range is reported as 0. Anchors beyond
  /// the end of `anchor_alive` count as alive. A non-finite tag position gives no ranges. Never throws.
  [[nodiscard]] std::vector<RangeMeasurement> measure(const Eigen::Vector2d& tag_xy,
                                                      std::span<const bool> anchor_alive);
  /// As above from the tag with index `tag_index` at `tag` (world frame, its own height); measure() is
  /// this with tag 0 at (tag_xy, tag_height).
  [[nodiscard]] std::vector<RangeMeasurement> measure_tag(const Eigen::Vector3d& tag, std::size_t tag_index,
                                                          std::span<const bool> anchor_alive);
  /// As above with every anchor alive.
  [[nodiscard]] std::vector<RangeMeasurement> measure(const Eigen::Vector2d& tag_xy);
  /// As measure_tag() with the caller's true distances and draws, one of each per anchor (the simulated
  /// World draws them from counters and computes every robot's distances at once), the ranges appended
  /// to `out` (so that a caller's buffers are reused from step to step); the seeded generator is not
  /// used. Anchors beyond the end of `distances` or `draws` give no range. Never throws.
  void measure_tag(std::size_t tag_index, std::span<const bool> anchor_alive, std::span<const double> distances,
                   std::span<const UwbDraws> draws, std::vector<RangeMeasurement>& out);

  /// Changes the outlier probability from now on (an NLOS burst in a fault scenario). A value outside
  /// [0, 1] is ignored and false returned. Never throws.
  bool set_outlier_probability(double probability) noexcept;

  [[nodiscard]] const UwbParams& params() const noexcept { return params_; }

 private:
  UwbParams params_;
  std::mt19937_64 rng_;
  std::vector<std::size_t> next_anchor_;  // round robin: each tag's next anchor

  // The anchors [first, end) this call of the tag ranges to (all, or the round robin's next one).
  [[nodiscard]] std::pair<std::size_t, std::size_t> scheduled(std::size_t tag_index) const;
};

enum class UwbStatus {
  ok,
  too_few_ranges,       ///< fewer than 3 usable ranges (finite, non-negative, to a finite anchor)
  degenerate_geometry,  ///< the anchors used lie on one horizontal line, or JᵀJ is ill-conditioned
  not_converged,        ///< Gauss–Newton hit max_iterations; position and covariance are its last iterate
};

[[nodiscard]] std::string to_string(UwbStatus status);

inline constexpr EnumName<UwbStatus> kUwbStatusNames[]{{UwbStatus::ok, "ok"},
                                                       {UwbStatus::too_few_ranges, "too_few_ranges"},
                                                       {UwbStatus::degenerate_geometry, "degenerate_geometry"},
                                                       {UwbStatus::not_converged, "not_converged"}};

/// Position variance [m²] reported when there is no fix, so that a filter that ignores the status
/// gives the placeholder position no weight.
inline constexpr double kUnknownPositionVariance = 1e12;

/// A 2-D position fix. Always finite: without a fix the position is the centroid of the finite anchors
/// (the origin if none) and the covariance is kUnknownPositionVariance·I.
struct UwbFix {
  UwbStatus status = UwbStatus::too_few_ranges;
  Eigen::Vector2d position = Eigen::Vector2d::Zero();                                   ///< [m] world frame
  Eigen::Matrix2d covariance = kUnknownPositionVariance * Eigen::Matrix2d::Identity();  ///< [m²]
  std::size_t ranges_used = 0;  ///< usable ranges kept in the final solution
  std::size_t rejected = 0;     ///< usable ranges dropped as outliers
  int iterations = 0;           ///< Gauss–Newton iterations, summed over every solve of the outlier search
};

/// Tuning of estimate_position. The defaults suit anchors tens of metres apart and σ of centimetres.
struct UwbEstimatorOptions {
  int max_iterations = 20;                 ///< Gauss–Newton iterations per solve
  double step_tolerance = 1e-10;           ///< [m] converged when a step is shorter than this
  double min_reciprocal_condition = 1e-8;  ///< λmin/λmax of the normal matrix below this is degenerate
  bool reject_outliers = true;             ///< drop gross outliers when 4 or more ranges are usable
  double outlier_confidence = 0.999;       ///< confidence of the residual χ² test (1 − false alarm rate)

  /// Throws ParameterError naming the dotted key, the value and the limit.
  void validate(const std::string& prefix = "uwb.estimator") const;
};

/// Upper `probability` quantile of the χ² distribution with `dof` degrees of freedom (for example
/// 13.8155 for 0.999 and 2 dof). Returns NaN for a probability outside (0, 1) or dof < 1.
[[nodiscard]] double chi_square_quantile(double probability, int dof);

/// Closed-form initial guess (paper section 2.2): the known height difference turns each range into a
/// horizontal range h_i, and differencing |p − a_i|² = h_i² against their mean gives a linear system in
/// p solved by least squares. Exact for noiseless ranges. Empty with fewer than 3 usable ranges or
/// when the anchors used lie on one horizontal line. Never throws.
[[nodiscard]] std::optional<Eigen::Vector2d> linear_position_guess(std::span<const Eigen::Vector3d> anchors,
                                                                   std::span<const RangeMeasurement> ranges,
                                                                   double tag_height,
                                                                   const UwbEstimatorOptions& options = {});

/// Maximum-likelihood 2-D position from ranges with the tag height known (paper section 2.2): the
/// linear guess, then Gauss–Newton on the 3-D range residuals, covariance σ²(JᵀJ)⁻¹.
/// Outliers: while the residual χ² test (n − 2 dof) fails and 4 or more ranges remain, the range whose
/// removal leaves the smallest residual after re-solving is dropped, unless the ranges cannot tell
/// which one it is (two subsets pass the test). If the test still fails the covariance is scaled by
/// χ²/dof, so that a filter gives the fix the weight it deserves.
/// Unusable ranges (non-finite, negative, unknown or non-finite anchor) are skipped; a non-finite tag
/// height or a σ that is not positive leaves none usable. Never throws; the position is always finite.
[[nodiscard]] UwbFix estimate_position(std::span<const Eigen::Vector3d> anchors,
                                       std::span<const RangeMeasurement> ranges, double tag_height,
                                       double range_noise_std, const UwbEstimatorOptions& options = {});

/// estimate_position of many rounds of ranges at once, fixes[i] from ranges[i]: their Gauss–Newton solves in SIMD
/// lanes, one round a lane, each lane iterating, halving its steps and stopping by estimate_position's rules, so
/// that every fix has estimate_position's bits, whatever the batch and the vector width. Throws
/// std::invalid_argument unless the spans have one size; otherwise as estimate_position.
void estimate_positions(std::span<const Eigen::Vector3d> anchors,
                        std::span<const std::span<const RangeMeasurement>> ranges, double tag_height,
                        double range_noise_std, std::span<UwbFix> fixes, const UwbEstimatorOptions& options = {});

/// The fix a robot takes from one round of its ranges: estimate_position with the anchors, the tag
/// height and the range noise of `uwb`. The one fix of a robot, whether its agent, the DDS world (for the
/// UWB metrics) or a rejoining node takes it. Never throws.
[[nodiscard]] UwbFix uwb_fix(const UwbParams& uwb, std::span<const RangeMeasurement> ranges);
/// uwb_fix of many rounds at once (estimate_positions), fixes[i] from ranges[i], each with uwb_fix's bits.
void uwb_fixes(const UwbParams& uwb, std::span<const std::span<const RangeMeasurement>> ranges,
               std::span<UwbFix> fixes);

/// Cramér–Rao bound of the 2-D position at `xy` with the tag height known, one range per anchor with
/// noise σ: (Σ u_i u_iᵀ / σ²)⁻¹ with u_i the horizontal part of the unit vector from anchor to tag.
/// Infinite on the diagonal when the information matrix is singular.
[[nodiscard]] Eigen::Matrix2d position_crb(std::span<const Eigen::Vector3d> anchors, const Eigen::Vector2d& xy,
                                           double tag_height, double range_noise_std);

}  // namespace formation
