#pragma once
// Recorded ranges and wheel speeds replayed through the robots' own Localizer (`formation localize`,
// formation.localize in Python), and the estimate compared with a recorded truth.

#include <Eigen/Core>

#include <cstddef>
#include <optional>
#include <span>
#include <vector>

#include "formation/localization/localizer.hpp"

namespace formation {

/// One recorded range: its time [s, any origin], anchor and tag indices, range [m].
struct TimedRange {
  double t = 0.0;
  std::size_t anchor = 0;
  std::size_t tag = 0;
  double range = 0.0;
};

/// One recorded odometry row: the wheel ground speeds [m/s] over the interval that ends at t [s].
struct OdometrySample {
  double t = 0.0;
  double v_left = 0.0;
  double v_right = 0.0;
};

/// One truth row: position [m] and heading [rad] (NaN when not recorded) at t [s].
struct TruthSample {
  double t = 0.0;
  double x = 0.0;
  double y = 0.0;
  double heading = 0.0;
};

/// The estimate after the measurements of one time stamp: pose and covariance (m², rad²).
struct EstimateRow {
  double t = 0.0;
  double x = 0.0;
  double y = 0.0;
  double heading = 0.0;
  double xx = 0.0;
  double xy = 0.0;
  double yy = 0.0;
};

/// What the ranges of one tag and anchor did (ranges mode; fix mode counts only).
struct ChannelSummary {
  std::size_t tag = 0;
  std::size_t anchor = 0;
  std::size_t count = 0;
  std::size_t rejected = 0;       ///< refused by the gate
  std::size_t downweighted = 0;   ///< fused with a Huber weight below 1
  double bias = 0.0;              ///< [m] the estimate at the end of the log
  double bias_std = 0.0;          ///< [m]
  std::vector<double> residuals;  ///< [m] measured − predicted range of every fused or refused range
};

struct ReplayResult {
  std::vector<EstimateRow> estimates;  ///< from the first usable estimate on
  std::vector<ChannelSummary> channels;
  double first_measurement_time = 0.0;        ///< [s]
  std::optional<double> first_estimate_time;  ///< [s] when the filter took its first fix
  std::size_t reinitializations = 0;
};

/// Replays the log in time order (odometry before ranges of the same time). With odometry each row
/// predicts over the interval since the previous row with its wheel speeds (wheel_base [m]); without,
/// the filter predicts at rest up to each range time, so that ekf.position_walk_std is the motion model.
/// The ranges of one time stamp are one on_ranges call. Both logs must be sorted by time. Never throws.
[[nodiscard]] ReplayResult replay_log(const UwbParams& uwb, const EkfParams& ekf, double wheel_base,
                                      const Eigen::Vector3d& start, std::span<const TimedRange> ranges,
                                      std::span<const OdometrySample> odometry);

/// The estimate against the truth, linearly interpolated at the estimate's times inside the truth's span.
struct TruthComparison {
  std::size_t compared = 0;
  double rmse = 0.0;  ///< [m] position
  double median = 0.0;
  double p95 = 0.0;
  double max = 0.0;
  std::optional<double> heading_rmse;  ///< [rad] when the truth has headings
  std::vector<double> times;           ///< [s] of each compared estimate
  std::vector<double> errors;          ///< [m] position error of each compared estimate
};

[[nodiscard]] TruthComparison compare_with_truth(std::span<const EstimateRow> estimates,
                                                 std::span<const TruthSample> truth);

}  // namespace formation
