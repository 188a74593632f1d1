#pragma once
// A robot's localization: its wheel odometry and its UWB ranges in, its pose estimate out. The robots run
// it (in the simulator and on DDS) and `formation localize` replays recorded logs through it, so that what
// a log measures is what the robots would have done. ekf.update chooses how ranges enter the filter:
// one least-squares fix per round (PoseEkf) or range by range with biases and Huber weights (RangeEkf).

#include <Eigen/Core>

#include <cstddef>
#include <optional>
#include <span>
#include <vector>

#include "formation/localization/pose_ekf.hpp"
#include "formation/localization/range_ekf.hpp"
#include "formation/localization/uwb.hpp"

namespace formation {

/// The cross-checks of the UWB and filter keys: several tags, or one off the centre, need ekf.update
/// ranges. Throws ParameterError naming the key.
void validate_localization(const UwbParams& uwb, const EkfParams& ekf);

/// The fix of one round of ranges alone, as Localizer::last_fix() has it: with ekf.update fix, uwb_fix of
/// them all; with ranges, tag 0's (estimate_position at its height), moved to the body centre along the
/// tag's lever arm at `heading` (rad, the filter's). The one definition for the robots, the DDS world's
/// UWB metrics and a rejoining node. Never throws.
[[nodiscard]] UwbFix round_fix(const UwbParams& uwb, UwbUpdate update, std::span<const RangeMeasurement> ranges,
                               double heading);

/// What happened to one range in ranges mode.
struct RangeOutcome {
  std::size_t tag = 0;
  std::size_t anchor = 0;
  RangeUpdateStatus status = RangeUpdateStatus::invalid_input;
  double residual = 0.0;  ///< [m] measured − predicted (bias included), before the update
};

class Localizer {
 public:
  /// Validates the keys (throws ParameterError). The robot believes it starts at `start` (x, y, θ)
  /// with the initial σ of `ekf`.
  Localizer(const UwbParams& uwb, const EkfParams& ekf, const Eigen::Vector3d& start);

  /// Wheel odometry: the body speeds (v [m/s], ω [rad/s]) held over dt [s]. Advances the clock by dt.
  void on_odometry(double v, double omega, double dt);
  /// on_odometry for many localizers at once, localizers[i] with speeds[i] = (v, ω): the fix-mode filters'
  /// predictions in one SIMD kernel (PoseEkf's array predict), each with the bits of its own on_odometry.
  /// The localizers are distinct; the spans have one size (else std::invalid_argument).
  static void on_odometry(std::span<Localizer* const> localizers, std::span<const Eigen::Vector2d> speeds, double dt);

  /// Ranges measured now. Fix mode: one fix, fused as a position. Ranges mode: until the first robust
  /// fix (the latest range of each anchor within ekf.fix_window) the ranges only gather; that fix is
  /// fused with the start pose when the gate accepts it and replaces it otherwise; from then on each
  /// range is fused on its own. Either mode re-initialises from a fix after ekf.reinit_after refusals
  /// in a row. Returns the status of the fix of these ranges alone. Never throws.
  UwbStatus on_ranges(std::span<const RangeMeasurement> ranges);
  /// on_ranges for many localizers at once, localizers[i] with ranges[i], statuses[i] what its on_ranges returns:
  /// the fixes of the fix-mode ones whose UWB installation is the first one's in one batch (uwb_fixes), each
  /// localizer ending as its own on_ranges leaves it, to the bit. The localizers are distinct; the spans have
  /// one size (else std::invalid_argument).
  static void on_ranges(std::span<Localizer* const> localizers, std::span<const std::vector<RangeMeasurement>> ranges,
                        std::span<UwbStatus> statuses);

  [[nodiscard]] Eigen::Vector3d pose() const;
  /// Over (x, y, θ): m², m·rad, rad².
  [[nodiscard]] Eigen::Matrix3d covariance() const;
  /// The fix of the last ranges alone (UWB metrics, and the fix the robot re-initialises from in fix mode);
  /// in ranges mode of tag 0's, moved to the body centre.
  [[nodiscard]] const UwbFix& last_fix() const noexcept { return last_fix_; }
  /// Ranges mode: whether the filter has taken its first fix; fix mode: always.
  [[nodiscard]] bool initialized() const noexcept { return initialized_; }
  /// Re-initialisations from a robust fix after consecutive refusals.
  [[nodiscard]] std::size_t reinitializations() const noexcept { return reinitializations_; }
  /// Ranges mode: what became of each range of the last on_ranges call.
  [[nodiscard]] std::span<const RangeOutcome> last_outcomes() const noexcept { return outcomes_; }
  /// The estimated bias [m] and its σ of a tag and anchor; 0 and 0 without bias estimation.
  [[nodiscard]] double bias(std::size_t tag, std::size_t anchor) const;
  [[nodiscard]] double bias_std(std::size_t tag, std::size_t anchor) const;
  [[nodiscard]] std::size_t tags() const noexcept { return tags_.size(); }
  [[nodiscard]] UwbUpdate mode() const noexcept { return ekf_params_.update; }

 private:
  struct Latest {
    double range = 0.0;
    double time = -1e300;
  };
  void fuse_ranges(std::span<const RangeMeasurement> ranges);
  /// Fix mode: last_fix_ fused as a position; its status.
  UwbStatus fuse_fix();
  /// The robust fix of the body from the freshest tag's latest ranges, the biases taken off.
  [[nodiscard]] std::optional<UwbFix> robust_fix() const;
  [[nodiscard]] int bias_index(std::size_t tag, std::size_t anchor) const;

  UwbParams uwb_;
  EkfParams ekf_params_;
  std::vector<Eigen::Vector3d> tags_;
  PoseEkf pose_ekf_;    // fix mode
  RangeEkf range_ekf_;  // ranges mode
  UwbFix last_fix_;
  std::vector<Latest> latest_;  // by tag · anchors + anchor
  std::vector<RangeOutcome> outcomes_;
  double clock_ = 0.0;
  bool initialized_ = true;
  std::size_t reinitializations_ = 0;
};

}  // namespace formation
