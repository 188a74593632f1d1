#include "formation/planning/plan_work.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>

#include "formation/core/validation.hpp"
#include "formation/planning/arc_length.hpp"
#include "formation/planning/path.hpp"
#include "formation/planning/route.hpp"
#include "formation/planning/velocity_profile.hpp"

namespace formation {

std::size_t tree_frames_per_sample(const std::vector<FollowerSpec>& followers) {
  // Heights from the leaves up: each follower comes after its parent, so a backward walk sees every
  // child before its parent.
  std::unordered_map<std::string, std::size_t> index{{std::string(kLeaderName), 0}};
  for (std::size_t i = 0; i < followers.size(); ++i) index.emplace(followers[i].name, i + 1);
  std::vector<std::size_t> height(followers.size() + 1, 0);
  for (std::size_t i = followers.size(); i-- > 0;) {
    std::size_t& parent = height[index.at(followers[i].parent)];
    parent = std::max(parent, height[i + 1] + 1);
  }
  // A follower of height H is asked for at arc lengths s plus each sequence of at most H − 1 steps of
  // ±h (its descendants' nested differences, each a sum rounded in its own order), the leader at those
  // of at most H − 1 steps once it has followers of followers: 2^H − 1 at most, the same as 2·H − 1
  // different multiples of h when the sums round alike, as they mostly do.
  const auto sequences = [](std::size_t h) { return (std::size_t{1} << h) - 1; };
  std::size_t frames = height[0] >= 2 ? sequences(height[0]) : 0;
  for (std::size_t r = 1; r < height.size(); ++r) frames += sequences(height[r]);
  return frames;
}

namespace {
// Units per sample for the leader's own sample (the profile, the arc-length inversion, the path's point and
// frame), whatever the formation: a small formation's pass is mostly this (bench_cost_model).
constexpr double kLeaderSampleUnits = 10.0;
}  // namespace

double plan_pass_units(double samples, std::size_t robots, std::size_t tree_frames, bool scaling) {
  const double per_sample = kLeaderSampleUnits + static_cast<double>(robots) * (scaling ? kScalingPassUnits : 1.0) +
                            static_cast<double>(tree_frames) * kTreeFrameUnits;
  return samples * per_sample;
}

void require_pass_budget(const PlanningParams& params, double duration, const std::vector<FollowerSpec>& followers,
                         bool scaling, double spent, const std::string& key, const std::string& why) {
  const std::size_t robots = followers.size() + 1;
  const double samples = std::floor(duration / params.dt) + 2.0;
  const std::size_t frames = tree_frames_per_sample(followers);
  const double units = spent + plan_pass_units(samples, robots, frames, scaling);
  if (!(units <= params.max_samples)) {
    std::string detail = std::to_string(robots) + " robots and " + format_value(kLeaderSampleUnits) +
                         " units of the leader's path per sample × " + format_value(duration) + " s / " +
                         format_value(params.dt) + " s";
    if (scaling) detail += ", " + format_value(kScalingPassUnits) + " units each while time scaling";
    if (frames > 0) detail += ", " + std::to_string(frames) + " frames of the followers' tree per sample";
    if (spent > 0.0) detail += ", " + format_value(spent) + " spent by the passes before";
    throw ParameterError(key, why + " would need " + format_value(units) + " samples (" + detail + "; limit " +
                                  format_value(params.max_samples) + ", raise it with --max-samples)");
  }
}

double unscaled_duration(const PlanningParams& params) {
  const ArcLengthTable arc(leader_path(params));
  const LeaderParams& leader = params.leader;
  // make_plan refuses a path this short; it takes no time.
  constexpr double kMinPathLength = 1e-3;  // m
  if (!(arc.length() >= kMinPathLength)) return 0.0;
  return MotionProfile::trapezoidal(arc.length(), leader.max_speed, leader.max_accel).duration();
}

}  // namespace formation
