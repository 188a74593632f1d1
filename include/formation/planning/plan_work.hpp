#pragma once
// The planner's work, counted from its inputs before it is done (docs/design.md, "The cost model"). The
// budget (PlanningParams::max_samples) is in work units: one unit is one robot-sample of a plan pass,
// and the other parts of a pass are weighted by what they cost measured against it (bench_cost_model).

#include <cstddef>
#include <string>
#include <vector>

#include "formation/planning/formation_shape.hpp"
#include "formation/planning/planning_params.hpp"

namespace formation {

/// Units per robot-sample of a time-scaling pass: a plan pass plus the wheel loads and the limits they lower.
inline constexpr double kScalingPassUnits = 1.5;

/// Units per frame a tree of followers computes: a follower's point at one arc length, its heading and θ'.
inline constexpr double kTreeFrameUnits = 2.0;

/// The frames one point of the leader's path counts as (its arc-length inversion costs as much).
inline constexpr std::size_t kLeaderFrameWeight = 10;

/// The frames PlanSampler computes per sample for a tree of followers (`followers` in the order of
/// formation_followers, each after its parent), the same at any depth: a follower with followers is made at
/// s and s ± h (three frames), a follower of the leader whose followers have followers also at (s ± h) ± h
/// (seven); the leader's path, once there is a follower of a follower, at s and s ± h, and also at
/// (s ± h) ± h once there is one two levels down (each kLeaderFrameWeight). O(followers).
[[nodiscard]] std::size_t tree_frames_per_sample(const std::vector<FollowerSpec>& followers);

/// The work units of one pass over `samples` plan samples of `robots` robots with `tree_frames` frames per
/// sample (tree_frames_per_sample), a time-scaling pass when `scaling`.
[[nodiscard]] double plan_pass_units(double samples, std::size_t robots, std::size_t tree_frames, bool scaling);

/// Refuses, before a pass over the samples of a plan of `duration` seconds, a pass whose work units
/// (plan_pass_units) and those of the passes before it (`spent`) would exceed params.max_samples: throws
/// ParameterError(key, why + " would need N samples (…; limit M, raise it with --max-samples)").
void require_pass_budget(const PlanningParams& params, double duration, const std::vector<FollowerSpec>& followers,
                         bool scaling, double spent, const std::string& key, const std::string& why);

/// The plan's duration before any time scaling, s: the leader's trapezoidal (or triangular) profile along its
/// path, as make_plan computes it first (for leader.path: auto, along the route it finds). Throws
/// ParameterError as make_plan for a path outside its domain or a route that does not exist.
[[nodiscard]] double unscaled_duration(const PlanningParams& params);

}  // namespace formation
