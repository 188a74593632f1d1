#include "formation/localization/replay.hpp"

#include <algorithm>
#include <cmath>

#include "formation/core/angles.hpp"
#include "formation/core/kinematics.hpp"

namespace formation {

namespace {

// The q-quantile of sorted values by linear interpolation between order statistics.
double quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  const double position = q * static_cast<double>(sorted.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(position));
  const std::size_t above = std::min(below + 1, sorted.size() - 1);
  return sorted[below] + (position - static_cast<double>(below)) * (sorted[above] - sorted[below]);
}

}  // namespace

ReplayResult replay_log(const UwbParams& uwb, const EkfParams& ekf, double wheel_base, const Eigen::Vector3d& start,
                        std::span<const TimedRange> ranges, std::span<const OdometrySample> odometry) {
  ReplayResult result;
  Localizer localizer(uwb, ekf, start);
  const std::size_t tags = localizer.tags();
  const std::size_t anchors = uwb.anchors.size();
  result.channels.resize(tags * anchors);
  for (std::size_t tag = 0; tag < tags; ++tag) {
    for (std::size_t a = 0; a < anchors; ++a) {
      result.channels[tag * anchors + a].tag = tag;
      result.channels[tag * anchors + a].anchor = a;
    }
  }
  const bool with_odometry = !odometry.empty();
  const double first_range = ranges.empty() ? 0.0 : ranges.front().t;
  result.first_measurement_time = with_odometry ? std::min(odometry.front().t, first_range) : first_range;

  std::size_t next_range = 0;
  std::size_t next_odometry = 0;
  std::optional<double> last_odometry_time;
  double clock = result.first_measurement_time;
  std::vector<RangeMeasurement> batch;
  while (next_range < ranges.size() || next_odometry < odometry.size()) {
    const bool odometry_first = next_odometry < odometry.size() &&
                                (next_range == ranges.size() || odometry[next_odometry].t <= ranges[next_range].t);
    const double t = odometry_first ? odometry[next_odometry].t : ranges[next_range].t;
    if (odometry_first) {
      const OdometrySample& o = odometry[next_odometry++];
      if (last_odometry_time) {
        const Eigen::Vector2d body = body_velocity({o.v_left, o.v_right}, wheel_base);
        localizer.on_odometry(body.x(), body.y(), o.t - *last_odometry_time);
      }
      last_odometry_time = o.t;
    } else {
      if (!with_odometry && t > clock) localizer.on_odometry(0.0, 0.0, t - clock);
      batch.clear();
      while (next_range < ranges.size() && ranges[next_range].t == t) {
        const TimedRange& r = ranges[next_range++];
        batch.push_back({r.anchor, r.range, r.tag});
      }
      static_cast<void>(localizer.on_ranges(batch));
      if (localizer.mode() == UwbUpdate::fix) {
        for (const RangeMeasurement& m : batch) {
          if (m.tag < tags && m.anchor < anchors) ++result.channels[m.tag * anchors + m.anchor].count;
        }
      }
      for (const RangeOutcome& outcome : localizer.last_outcomes()) {
        if (outcome.tag >= tags || outcome.anchor >= anchors) continue;
        ChannelSummary& channel = result.channels[outcome.tag * anchors + outcome.anchor];
        ++channel.count;
        if (outcome.status == RangeUpdateStatus::invalid_input) continue;
        channel.residuals.push_back(outcome.residual);
        if (outcome.status == RangeUpdateStatus::rejected_by_gate) ++channel.rejected;
        if (outcome.status == RangeUpdateStatus::downweighted) ++channel.downweighted;
      }
    }
    clock = std::max(clock, t);
    const bool more_now = (next_range < ranges.size() && ranges[next_range].t == t) ||
                          (next_odometry < odometry.size() && odometry[next_odometry].t == t);
    if (more_now || !localizer.initialized()) continue;
    if (!result.first_estimate_time) result.first_estimate_time = t;
    const Eigen::Vector3d pose = localizer.pose();
    const Eigen::Matrix3d p = localizer.covariance();
    result.estimates.push_back({t, pose.x(), pose.y(), pose.z(), p(0, 0), p(0, 1), p(1, 1)});
  }
  for (ChannelSummary& channel : result.channels) {
    channel.bias = localizer.bias(channel.tag, channel.anchor);
    channel.bias_std = localizer.bias_std(channel.tag, channel.anchor);
  }
  result.reinitializations = localizer.reinitializations();
  return result;
}

TruthComparison compare_with_truth(std::span<const EstimateRow> estimates, std::span<const TruthSample> truth) {
  TruthComparison c;
  if (truth.empty()) return c;
  double squared = 0.0;
  double heading_squared = 0.0;
  bool headings = true;
  std::size_t next = 0;
  for (const EstimateRow& e : estimates) {
    if (e.t < truth.front().t || e.t > truth.back().t) continue;
    while (next + 1 < truth.size() && truth[next + 1].t < e.t) ++next;
    const TruthSample& a = truth[next];
    const TruthSample& b = truth[std::min(next + 1, truth.size() - 1)];
    const double span = b.t - a.t;
    const double w = span > 0.0 ? (e.t - a.t) / span : 0.0;
    const double x = a.x + w * (b.x - a.x);
    const double y = a.y + w * (b.y - a.y);
    const double error = std::hypot(e.x - x, e.y - y);
    c.times.push_back(e.t);
    c.errors.push_back(error);
    squared += error * error;
    if (std::isfinite(a.heading) && std::isfinite(b.heading)) {
      const double heading = a.heading + w * wrap_angle(b.heading - a.heading);
      const double d = wrap_angle(e.heading - heading);
      heading_squared += d * d;
    } else {
      headings = false;
    }
  }
  c.compared = c.errors.size();
  if (c.compared == 0) return c;
  std::vector<double> sorted = c.errors;
  std::sort(sorted.begin(), sorted.end());
  const double n = static_cast<double>(c.compared);
  c.rmse = std::sqrt(squared / n);
  c.median = quantile(sorted, 0.5);
  c.p95 = quantile(sorted, 0.95);
  c.max = sorted.back();
  if (headings) c.heading_rmse = std::sqrt(heading_squared / n);
  return c;
}

}  // namespace formation
