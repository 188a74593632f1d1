#include "formation/localization/localizer.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "formation/core/same_bits.hpp"
#include "formation/core/validation.hpp"

namespace formation {

namespace {

// A tag's offset from the body centre in the world frame at `heading`: a fix is of the tag, the estimate
// of the body.
Eigen::Vector2d lever_arm(const Eigen::Vector3d& tag, double heading) {
  return {std::cos(heading) * tag.x() - std::sin(heading) * tag.y(),
          std::sin(heading) * tag.x() + std::cos(heading) * tag.y()};
}

}  // namespace

UwbFix round_fix(const UwbParams& uwb, UwbUpdate update, std::span<const RangeMeasurement> ranges, double heading) {
  if (update == UwbUpdate::fix) return uwb_fix(uwb, ranges);
  const Eigen::Vector3d tag = uwb.tags.empty() ? Eigen::Vector3d(0.0, 0.0, uwb.tag_height) : uwb.tags[0];
  std::vector<RangeMeasurement> first_tag;
  for (const RangeMeasurement& m : ranges) {
    if (m.tag == 0 && m.anchor < uwb.anchors.size()) first_tag.push_back(m);
  }
  UwbFix fix = estimate_position(uwb.anchors, first_tag, tag.z(), uwb.range_noise_std);
  if (fix.status == UwbStatus::ok) fix.position -= lever_arm(tag, heading);
  return fix;
}

void validate_localization(const UwbParams& uwb, const EkfParams& ekf) {
  if (ekf.update == UwbUpdate::ranges) return;
  if (uwb.tags.size() > 1 || (uwb.tags.size() == 1 && !uwb.tags[0].head<2>().isZero())) {
    throw ParameterError("uwb.tags", std::to_string(uwb.tags.size()) +
                                         " tags, or one off the centre, need ekf.update: ranges (a fix is of one "
                                         "point)");
  }
  if (uwb.estimate_bias) throw ParameterError("uwb.estimate_bias", "true needs ekf.update: ranges");
  if (uwb.schedule == UwbSchedule::round_robin) {
    throw ParameterError("uwb.schedule", "round_robin needs ekf.update: ranges (a fix needs three ranges at once)");
  }
}

Localizer::Localizer(const UwbParams& uwb, const EkfParams& ekf, const Eigen::Vector3d& start)
    : uwb_(uwb),
      ekf_params_(ekf),
      tags_(uwb.body_tags()),
      pose_ekf_(ekf),
      range_ekf_(ekf, ekf.update == UwbUpdate::ranges && uwb.estimate_bias ? tags_.size() * uwb.anchors.size() : 0,
                 uwb.bias_prior_std, uwb.bias_walk_std),
      latest_(tags_.size() * uwb.anchors.size()),
      initialized_(ekf.update == UwbUpdate::fix) {
  uwb_.validate("uwb");
  validate_localization(uwb_, ekf_params_);
  pose_ekf_.initialize(start);
  range_ekf_.initialize(start, pose_ekf_.covariance());
}

void Localizer::on_odometry(double v, double omega, double dt) {
  if (ekf_params_.update == UwbUpdate::fix) {
    static_cast<void>(pose_ekf_.predict(v, omega, dt));
  } else if (range_ekf_.predict(v, omega, dt) == EkfPredictStatus::ok) {
    clock_ += dt;
  }
}

void Localizer::on_odometry(std::span<Localizer* const> localizers, std::span<const Eigen::Vector2d> speeds,
                            double dt) {
  if (speeds.size() != localizers.size()) throw std::invalid_argument("Localizer::on_odometry: arrays of one size (" + std::to_string(localizers.size()) +
                                " localizers, " + std::to_string(speeds.size()) + " speeds)");
  // The fix-mode filters in blocks, on the stack; a ranges-mode one steps on its own.
  constexpr std::size_t kBlock = 64;
  PoseEkf* filters[kBlock];
  Eigen::Vector2d filter_speeds[kBlock];
  std::size_t n = 0;
  for (std::size_t i = 0; i < localizers.size(); ++i) {
    Localizer& l = *localizers[i];
    if (l.ekf_params_.update != UwbUpdate::fix) {
      l.on_odometry(speeds[i].x(), speeds[i].y(), dt);
      continue;
    }
    filters[n] = &l.pose_ekf_;
    filter_speeds[n++] = speeds[i];
    if (n == kBlock) {
      PoseEkf::predict(std::span(filters, n), std::span(filter_speeds, n), dt);
      n = 0;
    }
  }
  PoseEkf::predict(std::span(filters, n), std::span(filter_speeds, n), dt);
}

UwbStatus Localizer::fuse_fix() {
  if (last_fix_.status != UwbStatus::ok) return last_fix_.status;
  if (pose_ekf_.update_position(last_fix_.position, last_fix_.covariance) == EkfUpdateStatus::rejected_by_gate &&
      pose_ekf_.consecutive_rejections() >= ekf_params_.reinit_after) {
    pose_ekf_.reanchor(last_fix_.position, last_fix_.covariance);
    ++reinitializations_;
  }
  return last_fix_.status;
}

void Localizer::on_ranges(std::span<Localizer* const> localizers, std::span<const std::vector<RangeMeasurement>> ranges,
                          std::span<UwbStatus> statuses) {
  if (ranges.size() != localizers.size() || statuses.size() != localizers.size()) {
    throw std::invalid_argument("Localizer::on_ranges: arrays of one size (" + std::to_string(localizers.size()) +
                                " localizers, " + std::to_string(ranges.size()) + " range sets, " +
                                std::to_string(statuses.size()) + " statuses)");
  }
  // The fix-mode localizers with the first one's installation in one batch; any other on its own.
  const Localizer* first = nullptr;
  std::vector<std::size_t> batched;
  for (std::size_t i = 0; i < localizers.size(); ++i) {
    const Localizer& l = *localizers[i];
    if (l.ekf_params_.update == UwbUpdate::fix && !first) first = &l;
    const bool shared = first && l.ekf_params_.update == UwbUpdate::fix && l.uwb_.anchors == first->uwb_.anchors &&
                        same_bits(l.uwb_.tag_height, first->uwb_.tag_height) &&
                        same_bits(l.uwb_.range_noise_std, first->uwb_.range_noise_std);
    if (shared) {
      batched.push_back(i);
    } else {
      statuses[i] = localizers[i]->on_ranges(ranges[i]);
    }
  }
  if (batched.empty()) return;
  std::vector<std::span<const RangeMeasurement>> rounds(batched.size());
  for (std::size_t k = 0; k < batched.size(); ++k) rounds[k] = ranges[batched[k]];
  std::vector<UwbFix> fixes(batched.size());
  uwb_fixes(first->uwb_, rounds, fixes);
  for (std::size_t k = 0; k < batched.size(); ++k) {
    Localizer& l = *localizers[batched[k]];
    l.last_fix_ = fixes[k];
    statuses[batched[k]] = l.fuse_fix();
  }
}

UwbStatus Localizer::on_ranges(std::span<const RangeMeasurement> ranges) {
  last_fix_ = round_fix(uwb_, ekf_params_.update, ranges, range_ekf_.pose().z());
  if (ekf_params_.update == UwbUpdate::fix) return fuse_fix();
  outcomes_.clear();
  for (const RangeMeasurement& m : ranges) {
    if (m.tag >= tags_.size() || m.anchor >= uwb_.anchors.size()) continue;
    latest_[m.tag * uwb_.anchors.size() + m.anchor] = {m.range_m, clock_};
  }
  if (!initialized_) {
    if (const std::optional<UwbFix> fix = robust_fix()) {
      if (range_ekf_.position_distance(fix->position, fix->covariance) <= ekf_params_.gate) {
        static_cast<void>(range_ekf_.update_position(fix->position, fix->covariance));
      } else {
        range_ekf_.reanchor(fix->position, fix->covariance);
      }
      initialized_ = true;
    }
    return last_fix_.status;
  }
  fuse_ranges(ranges);
  return last_fix_.status;
}

void Localizer::fuse_ranges(std::span<const RangeMeasurement> ranges) {
  for (const RangeMeasurement& m : ranges) {
    RangeOutcome outcome{m.tag, m.anchor, RangeUpdateStatus::invalid_input, 0.0};
    if (m.tag < tags_.size() && m.anchor < uwb_.anchors.size()) {
      const RangeUpdateResult result = range_ekf_.update_range(
          {tags_[m.tag], uwb_.anchors[m.anchor], bias_index(m.tag, m.anchor), m.range_m, uwb_.range_noise_std});
      outcome.status = result.status;
      outcome.residual = result.residual;
      if (result.status == RangeUpdateStatus::rejected_by_gate &&
          range_ekf_.consecutive_rejections() >= ekf_params_.reinit_after) {
        if (const std::optional<UwbFix> fix = robust_fix()) {
          range_ekf_.reanchor(fix->position, fix->covariance);
          ++reinitializations_;
        }
      }
    }
    outcomes_.push_back(outcome);
  }
}

std::optional<UwbFix> Localizer::robust_fix() const {
  const std::size_t anchors = uwb_.anchors.size();
  std::vector<RangeMeasurement> best;
  std::size_t best_tag = 0;
  for (std::size_t tag = 0; tag < tags_.size(); ++tag) {
    std::vector<RangeMeasurement> fresh;
    for (std::size_t a = 0; a < anchors; ++a) {
      const Latest& l = latest_[tag * anchors + a];
      if (clock_ - l.time <= ekf_params_.fix_window) fresh.push_back({a, l.range - bias(tag, a), tag});
    }
    if (fresh.size() > best.size()) {
      best = std::move(fresh);
      best_tag = tag;
    }
  }
  UwbFix fix = estimate_position(uwb_.anchors, best, tags_[best_tag].z(), uwb_.range_noise_std);
  if (fix.status != UwbStatus::ok) return std::nullopt;
  fix.position -= lever_arm(tags_[best_tag], range_ekf_.pose().z());
  return fix;
}

int Localizer::bias_index(std::size_t tag, std::size_t anchor) const {
  if (range_ekf_.biases() == 0) return -1;
  return static_cast<int>(tag * uwb_.anchors.size() + anchor);
}

double Localizer::bias(std::size_t tag, std::size_t anchor) const {
  const int i = tag < tags_.size() && anchor < uwb_.anchors.size() ? bias_index(tag, anchor) : -1;
  return i < 0 ? 0.0 : range_ekf_.bias(static_cast<std::size_t>(i));
}

double Localizer::bias_std(std::size_t tag, std::size_t anchor) const {
  const int i = tag < tags_.size() && anchor < uwb_.anchors.size() ? bias_index(tag, anchor) : -1;
  return i < 0 ? 0.0 : range_ekf_.bias_std(static_cast<std::size_t>(i));
}

Eigen::Vector3d Localizer::pose() const {
  return ekf_params_.update == UwbUpdate::fix ? pose_ekf_.pose() : range_ekf_.pose();
}

Eigen::Matrix3d Localizer::covariance() const {
  return ekf_params_.update == UwbUpdate::fix ? pose_ekf_.covariance() : range_ekf_.covariance();
}

}  // namespace formation
