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
  std::unordered_map<std::string, std::size_t> index{{std::string(kLeaderName), 0}};
  for (std::size_t i = 0; i < followers.size(); ++i) index.emplace(followers[i].name, i + 1);
  std::vector<std::size_t> parent(followers.size() + 1, 0);
  for (std::size_t i = 0; i < followers.size(); ++i) parent[i + 1] = index.at(followers[i].parent);
  // Heights (capped at 2, all the frames tell apart) from the leaves up: each follower comes after its parent.
  std::vector<std::size_t> height(followers.size() + 1, 0);
  for (std::size_t r = followers.size(); r >= 1; --r)
    height[parent[r]] = std::max(height[parent[r]], std::min<std::size_t>(height[r] + 1, 2));
  std::size_t frames = 0;
  std::size_t leader_need = 0;  // the most a follower of the leader needs of its path: 1 at s ± h, 2 also (s ± h) ± h
  for (std::size_t r = 1; r < height.size(); ++r) {
    if (height[r] == 0) continue;
    frames += 3;
    if (parent[r] == 0) {
      leader_need = std::max(leader_need, height[r]);
      if (height[r] >= 2) frames += 4;
    }
  }
  if (leader_need >= 1) frames += kLeaderFrameWeight * (leader_need >= 2 ? 7 : 3);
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
