// The closed loop (simulator.hpp, world.hpp, run_summary.hpp, io/run_output.hpp): tracking without
// noise, closed against open loop under UWB noise, the UWB error against the Cramér–Rao bound, faults
// (pushes, anchor failures), the leader's broadcast, determinism and the result files.
//
// Every number asserted here comes from an independent computation (the geometry's CRB, the trace
// itself, a second run) or from a documented requirement, never from a previous output of the code.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "formation/core/angles.hpp"
#include "formation/io/run_output.hpp"
#include "formation/localization/uwb.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/simulator.hpp"
#include "formation/sim/world.hpp"

namespace formation {
namespace {

// The requirements these tests hold the closed loop to.
constexpr double kNoiselessTrackingLimit = 0.01;  // [m] every robot, the whole run
constexpr double kRecoveryTolerance = 0.05;       // [m] FaultParams::recovery_tolerance default
constexpr double kPush = 1.0;                     // [m]

// The estimator needs σ > 0; 1 µm is far below anything the controllers notice.
constexpr double kTinyRangeNoise = 1e-6;

Scenario noiseless(Scenario s) {
  s.uwb.range_noise_std = kTinyRangeNoise;
  s.sim.odometry_noise = 0.0;
  s.motor.left_mismatch = MotorMismatch{};
  s.motor.right_mismatch = MotorMismatch{};
  return s;
}

// The paper's headings over a third of its distance: a run of ~60 s instead of ~140 s.
Scenario short_scenario() {
  Scenario s;
  s.leader.goal = {40.0, 10.0, deg_to_rad(30.0)};
  return s;
}

std::vector<double> tracking_errors(const RobotTrace& trace) {
  std::vector<double> e;
  for (std::size_t k = 0; k < trace.truth.size(); ++k) {
    e.push_back(std::hypot(trace.truth[k].x - trace.reference[k].x, trace.truth[k].y - trace.reference[k].y));
  }
  return e;
}

double max_of(const std::vector<double>& values) { return *std::max_element(values.begin(), values.end()); }

// RMS over all pairs and times of (|p_a − p_b| − |r_a − r_b|), recomputed from the traces.
double formation_rms(const SimResult& result) {
  double sum = 0.0;
  std::size_t count = 0;
  for (std::size_t a = 0; a < result.robots.size(); ++a) {
    for (std::size_t b = a + 1; b < result.robots.size(); ++b) {
      const RobotTrace& ta = result.robots[a];
      const RobotTrace& tb = result.robots[b];
      for (std::size_t k = 0; k < result.times.size(); ++k) {
        const double actual = std::hypot(ta.truth[k].x - tb.truth[k].x, ta.truth[k].y - tb.truth[k].y);
        const double planned = std::hypot(ta.reference[k].x - tb.reference[k].x, ta.reference[k].y - tb.reference[k].y);
        sum += (actual - planned) * (actual - planned);
        ++count;
      }
    }
  }
  return std::sqrt(sum / static_cast<double>(count));
}

const RobotTrace& trace_of(const SimResult& result, const std::string& name) {
  for (const RobotTrace& trace : result.robots) {
    if (trace.name == name) return trace;
  }
  throw std::invalid_argument("no robot " + name);
}

std::size_t index_at(const SimResult& result, double t) {
  return static_cast<std::size_t>(std::lower_bound(result.times.begin(), result.times.end(), t - 1e-9) -
                                  result.times.begin());
}

bool all_finite(const RobotTrace& trace) {
  for (std::size_t k = 0; k < trace.truth.size(); ++k) {
    for (const double value :
         {trace.truth[k].x, trace.truth[k].y, trace.truth[k].heading, trace.estimate[k].x, trace.estimate[k].y,
          trace.estimate[k].heading, trace.v[k], trace.omega[k], trace.command[k].v, trace.command[k].omega,
          trace.wheels[k].left, trace.wheels[k].right}) {
      if (!std::isfinite(value)) return false;
    }
  }
  return true;
}

TEST(ClosedLoop, NoiselessWithMatchedMotorsEveryRobotTracksItsReferenceWithinOneCentimetre) {
  const Scenario s = noiseless(Scenario{});  // the paper's whole scenario
  const Plan plan = plan_scenario(s);
  const SimResult result = simulate(s, plan);
  const RunSummary summary = summarize(s, plan, result);
  ASSERT_EQ(result.robots.size(), 3u);
  for (std::size_t i = 0; i < result.robots.size(); ++i) {
    const double worst = max_of(tracking_errors(result.robots[i]));
    std::cout << "[measured] noiseless " << result.robots[i].name << ": max tracking error " << worst << " m\n";
    EXPECT_LT(worst, kNoiselessTrackingLimit) << result.robots[i].name;
    EXPECT_DOUBLE_EQ(summary.robots[i].position_max_m, worst);
    EXPECT_TRUE(all_finite(result.robots[i]));
  }
  // The run covers the whole plan and the settling time after it.
  EXPECT_GE(result.times.back(), plan.leader.duration() + s.sim.settle_time - 1e-9);
}

TEST(ClosedLoop, NoiselessTreeOfDepthThreeTracksItsReferenceWithinOneCentimetreToTheEnd) {
  // Each robot follows the one in front: a follower's reference comes from its own leader's broadcast,
  // three deep, and must stay exact as the formation slows to a stop and holds (a follower's broadcast
  // without its turn-rate rate left the last follower 4.7 m off here, and one with its reference's heading at
  // rest, which is its parent's by convention, not the one it stopped with, 0.49 m).
  Scenario s = short_scenario();
  s.leader.path = PathKind::hermite;
  s.formation.shape = FormationShape::custom;
  s.formation.followers = {
      {"second", {-4.0, 0.0}, "leader"}, {"third", {-4.0, 0.0}, "second"}, {"fourth", {-4.0, 0.0}, "third"}};
  s = noiseless(s);
  const Plan plan = plan_scenario(s);
  const SimResult result = simulate(s, plan);
  ASSERT_EQ(result.robots.size(), 4u);
  for (const RobotTrace& trace : result.robots) {
    const double worst = max_of(tracking_errors(trace));
    std::cout << "[measured] noiseless tree " << trace.name << ": max tracking error " << worst << " m\n";
    EXPECT_LT(worst, kNoiselessTrackingLimit) << trace.name;
    EXPECT_LT(std::abs(wrap_angle(trace.truth.back().heading - trace.reference.back().heading)), deg_to_rad(1.0))
        << trace.name;
  }
}

// `depth` followers behind a leader driving 20 m straight, snaking through rows of 7 robots 3 m apart (within the
// default anchors) under the default noise: as a chain (each robot following the one before it) or flat (every
// robot following the leader, at the same places).
Scenario snake(std::size_t depth, bool chained, std::uint64_t seed) {
  Scenario s;
  s.sim.seed = seed;
  s.leader.start = {0.0, 0.0, 0.0};
  s.leader.goal = {20.0, 0.0, 0.0};
  s.formation.shape = FormationShape::custom;
  constexpr std::size_t kColumns = 7;
  const auto place = [](std::size_t k) {
    const std::size_t row = k / kColumns;
    const std::size_t column = row % 2 == 0 ? k % kColumns : kColumns - 1 - k % kColumns;
    return Eigen::Vector2d(-3.0 * static_cast<double>(row), -3.0 * static_cast<double>(column));
  };
  for (std::size_t k = 1; k <= depth; ++k) {
    const std::string parent = chained && k > 1 ? "c" + std::to_string(k - 1) : "leader";
    s.formation.followers.push_back({"c" + std::to_string(k), place(k) - (chained ? place(k - 1) : place(0)), parent});
  }
  return s;
}

double mean_of(const std::vector<double>& values) {
  double sum = 0.0;
  for (const double value : values) sum += value;
  return sum / static_cast<double>(values.size());
}

TEST(Chain, AFollowersTrackingErrorDoesNotGrowWithItsDepth) {
  // Each follower hands its children the frame it steers to (its reference), so that its own tracking error
  // and its heading error times the offset do not add up level after level (string stability): every robot of
  // a 40-deep chain tracks its plan about as well as at the same place in a flat formation, where what is left
  // is the leader's estimate (its heading error turns the whole formation) and the robot's own noise.
  constexpr std::size_t kDepth = 40;
  constexpr double kFactor = 1.25;  // measured: at most 1.09 (handing on the estimate: 8.5, 0.36 m at depth 40)
  for (const std::uint64_t seed : {1U, 2U}) {
    const Scenario chained = snake(kDepth, true, seed);
    const Scenario flat = snake(kDepth, false, seed);
    const Plan chained_plan = plan_scenario(chained);
    const Plan flat_plan = plan_scenario(flat);
    const SimResult chain = simulate(chained, chained_plan);
    const SimResult grid = simulate(flat, flat_plan);
    ASSERT_EQ(chain.robots.size(), kDepth + 1);
    double worst = 0.0;
    for (std::size_t k = 1; k <= kDepth; ++k) {
      const std::string name = "c" + std::to_string(k);
      const double in_chain = mean_of(tracking_errors(trace_of(chain, name)));
      const double in_grid = mean_of(tracking_errors(trace_of(grid, name)));
      EXPECT_LT(in_chain, kFactor * in_grid) << "seed " << seed << ", depth " << k;
      worst = std::max(worst, in_chain / in_grid);
    }
    std::cout << "[measured] seed " << seed << ": depth 1 " << mean_of(tracking_errors(trace_of(chain, "c1")))
              << " m, depth " << kDepth << " " << mean_of(tracking_errors(trace_of(chain, "c40")))
              << " m chained; the largest ratio to the flat formation's error " << worst << "\n";
  }
}

// The RMS over a run's fixes of √trace(CRB) at the true positions: what an efficient estimator's error
// must be. From the geometry alone.
double crb_rmse(const std::vector<Eigen::Vector3d>& anchors, const std::vector<Eigen::Vector2d>& positions,
                const UwbParams& uwb) {
  double sum = 0.0;
  for (const Eigen::Vector2d& p : positions)
    sum += position_crb(anchors, p, uwb.tag_height, uwb.range_noise_std).trace();
  return std::sqrt(sum / static_cast<double>(positions.size()));
}

TEST(DefaultNoise, ClosedLoopKeepsTheFormationTighterThanOpenLoopAndUwbMeetsTheCramerRaoBound) {
  const Scenario closed_scenario;  // the defaults: σ = 0.1 m, 4 anchors, mismatched motors
  Scenario open_scenario;
  open_scenario.control.mode = ControlMode::open_loop;
  const Plan closed_plan = plan_scenario(closed_scenario);
  const Plan open_plan = plan_scenario(open_scenario);
  const SimResult closed = simulate(closed_scenario, closed_plan);
  const SimResult open = simulate(open_scenario, open_plan);
  const RunSummary closed_summary = summarize(closed_scenario, closed_plan, closed);
  const RunSummary open_summary = summarize(open_scenario, open_plan, open);

  const double closed_rms = formation_rms(closed);
  const double open_rms = formation_rms(open);
  std::cout << "[measured] formation RMS distance error: closed loop " << closed_rms << " m, open loop " << open_rms
            << " m\n";
  EXPECT_NEAR(closed_summary.formation_rms_error_m, closed_rms, 1e-12);
  EXPECT_NEAR(open_summary.formation_rms_error_m, open_rms, 1e-12);
  EXPECT_LT(closed_rms, open_rms);

  // The leader's UWB fixes: unbiased, and as accurate as the anchors' geometry allows. The bound is
  // evaluated on the plan's reference positions (the leader is within centimetres of them).
  const RobotTrace& leader = closed.robots[0];
  std::vector<Eigen::Vector2d> positions;
  double squared = 0.0;
  Eigen::Vector2d bias = Eigen::Vector2d::Zero();
  for (const FixSample& fix : leader.fixes) {
    ASSERT_EQ(fix.status, UwbStatus::ok) << "t = " << fix.t;
    const ReferenceState r = reference_at(closed_plan, 0, fix.t);
    positions.emplace_back(r.x, r.y);
    squared += (fix.position - fix.truth).squaredNorm();
    bias += fix.position - fix.truth;
  }
  const double n = static_cast<double>(leader.fixes.size());
  const double rmse = std::sqrt(squared / n);
  bias /= n;
  const double bound = crb_rmse(closed_scenario.uwb.anchors, positions, closed_scenario.uwb);
  std::cout << "[measured] leader UWB RMSE " << rmse << " m over " << leader.fixes.size() << " fixes; CRB " << bound
            << " m; mean error (" << bias.x() << ", " << bias.y() << ") m\n";
  EXPECT_NEAR(closed_summary.robots[0].uwb_rmse_m, rmse, 1e-12);
  // ~1400 fixes: the RMSE of an efficient estimator is within a few percent of the bound; 10 % allows
  // for the small-sample spread and the estimator's second-order bias at σ/range ≈ 1e-3.
  EXPECT_NEAR(rmse, bound, 0.10 * bound);
  EXPECT_GT(rmse, 0.05);
  EXPECT_LT(rmse, 0.2);
  // Unbiased: the mean error is within 4 standard errors of zero (σ_mean ≈ bound/√(2n) per axis).
  EXPECT_LT(bias.norm(), 4.0 * bound / std::sqrt(n));
  // Ten fixes a second.
  EXPECT_NEAR(n, closed.times.back() * closed_scenario.uwb.rate + 1.0, 1.0);
}

// A follower pushed 1 m sideways at t = 60 s. The noiseless configuration: under the default range
// noise the followers' tracking error already reaches a few centimetres, so that "back within 5 cm"
// would measure the noise as much as the recovery.
Scenario pushed(ControlMode mode) {
  Scenario s = noiseless(Scenario{});
  s.control.mode = mode;
  s.sim.duration = 75.0;  // the push, its recovery (~7 s) and the hold after it
  s.faults.pushes = {{"left", 60.0, {0.0, kPush}}};
  return s;
}

TEST(Faults, PushedFollowerReturnsWithinFiveCentimetresInClosedLoop) {
  const Scenario s = pushed(ControlMode::closed_loop);
  const Plan plan = plan_scenario(s);
  const SimResult result = simulate(s, plan);
  const RunSummary summary = summarize(s, plan, result);
  ASSERT_EQ(summary.faults.size(), 1u);
  const FaultRecovery& fault = summary.faults[0];
  EXPECT_EQ(fault.kind, "push");
  EXPECT_EQ(fault.time_s, 60.0);
  ASSERT_TRUE(fault.recovery_time_s.has_value()) << "never recovered";
  const double recovery = *fault.recovery_time_s;
  EXPECT_GT(recovery, 0.0);
  EXPECT_NEAR(fault.peak_error_m, kPush, 0.1);

  const std::vector<double> error = tracking_errors(trace_of(result, "left"));
  const std::size_t push = index_at(result, 60.0);
  const std::size_t back = index_at(result, 60.0 + recovery);
  // Before the push the follower is on its place, right after it 1 m off.
  const double before = max_of({error.begin(), error.begin() + static_cast<long>(push)});
  EXPECT_LT(before, kNoiselessTrackingLimit);
  EXPECT_NEAR(error[push + 1], kPush, 0.02);
  // Margin for "stays back": the follower's own noiseless tracking error before the push.
  const double after = max_of({error.begin() + static_cast<long>(back), error.end()});
  std::cout << "[measured] closed-loop push: recovered in " << recovery << " s, peak " << fault.peak_error_m
            << " m, max error afterwards " << after << " m (before the push " << before << " m)\n";
  EXPECT_LE(error[back], kRecoveryTolerance);
  EXPECT_LT(after, kRecoveryTolerance + before);
  // Recovery is a property of the error, recomputed from the trace: the first time after the push
  // from which it stays within the tolerance for recovery_hold.
  for (std::size_t k = push + 1; k < back; ++k) {
    const double hold_end = result.times[k] + s.faults.recovery_hold;
    bool held = true;
    for (std::size_t j = k; j < error.size() && result.times[j] <= hold_end + 1e-9; ++j) {
      held = held && error[j] <= kRecoveryTolerance;
    }
    ASSERT_FALSE(held) << "already recovered at t = " << result.times[k];
  }
  // The other robots did not notice.
  for (const char* name : {"leader", "right"}) {
    EXPECT_LT(max_of(tracking_errors(trace_of(result, name))), kNoiselessTrackingLimit) << name;
  }
}

TEST(Faults, PushedFollowerNeverReturnsInOpenLoop) {
  const Scenario s = pushed(ControlMode::open_loop);
  const Plan plan = plan_scenario(s);
  Scenario unpushed_scenario = pushed(ControlMode::open_loop);
  unpushed_scenario.faults.pushes.clear();
  const Plan unpushed_plan = plan_scenario(unpushed_scenario);
  const SimResult result = simulate(s, plan);
  const SimResult unpushed = simulate(unpushed_scenario, unpushed_plan);
  const RunSummary summary = summarize(s, plan, result);
  ASSERT_EQ(summary.faults.size(), 1u);
  EXPECT_FALSE(summary.faults[0].recovery_time_s.has_value()) << *summary.faults[0].recovery_time_s;
  // The paper's follower drives on the leader's broadcasts alone: the push translates its whole
  // future path by the push, exactly, and nothing ever takes it back.
  const RobotTrace& a = trace_of(result, "left");
  const RobotTrace& b = trace_of(unpushed, "left");
  for (std::size_t k = index_at(result, 60.5); k < a.truth.size(); k += 100) {
    EXPECT_NEAR(a.truth[k].x - b.truth[k].x, 0.0, 1e-6) << "t = " << result.times[k];
    EXPECT_NEAR(a.truth[k].y - b.truth[k].y, kPush, 1e-6) << "t = " << result.times[k];
  }
}

// The leader's broadcast is its estimate, which its UWB fixes move: push the LEADER and compare with the
// same run unpushed (same seed, so every other random draw is the same).
TEST(Broadcast, FollowersSeeTheLeaderOnlyThroughItsEstimateAtTheUwbRate) {
  Scenario base = short_scenario();
  base.sim.duration = 30.0;
  Scenario push = base;
  push.faults.pushes = {{"leader", 20.045, {0.0, kPush}}};  // between two fixes: the truth jumps at 20.05 s
  const Plan base_plan = plan_scenario(base);
  const Plan push_plan = plan_scenario(push);
  const SimResult a = simulate(base, base_plan);
  const SimResult b = simulate(push, push_plan);
  const auto first_difference = [&](auto&& differs) {
    for (std::size_t k = 0; k < a.times.size(); ++k) {
      if (differs(k)) return k;
    }
    return a.times.size();
  };
  const RobotTrace& la = a.robots[0];
  const RobotTrace& lb = b.robots[0];
  const std::size_t pushed_at = first_difference([&](std::size_t k) { return la.truth[k].y != lb.truth[k].y; });
  const std::size_t estimate_moved =
      first_difference([&](std::size_t k) { return la.estimate[k].x != lb.estimate[k].x; });
  const std::size_t followers_moved = first_difference([&](std::size_t k) {
    for (std::size_t i = 1; i < a.robots.size(); ++i) {
      if (a.robots[i].command[k].v != b.robots[i].command[k].v ||
          a.robots[i].command[k].omega != b.robots[i].command[k].omega) {
        return true;
      }
    }
    return false;
  });
  const std::size_t ranging_period = static_cast<std::size_t>(std::lround(1.0 / (base.uwb.rate * base.sim.dt)));
  ASSERT_LT(pushed_at, a.times.size());
  EXPECT_NEAR(a.times[pushed_at], 20.05, 1e-9);
  EXPECT_NEAR(lb.truth[pushed_at].y - la.truth[pushed_at].y, kPush, 1e-9);
  // Nothing changes for the leader's software until its next fix, nor for the followers until the
  // leader's next broadcast: both at the first UWB instant after the push.
  EXPECT_GT(estimate_moved, pushed_at);
  EXPECT_EQ(estimate_moved % ranging_period, 0u);
  EXPECT_EQ(estimate_moved - pushed_at, ranging_period / 2);
  EXPECT_EQ(followers_moved, estimate_moved);
  for (std::size_t k = pushed_at; k < estimate_moved; ++k) {
    EXPECT_EQ(la.command[k].v, lb.command[k].v) << "the leader's controller saw its true pose at t = " << a.times[k];
  }
  // The leader's filter refuses the jump at first and re-anchors on UWB later; until then it believes
  // it is on its path and so do the followers, although the leader is truly 1 m off.
  const std::size_t reanchored = first_difference([&](std::size_t k) {
    return std::hypot(la.estimate[k].x - lb.estimate[k].x, la.estimate[k].y - lb.estimate[k].y) > 0.5 * kPush;
  });
  ASSERT_LT(reanchored, a.times.size());
  EXPECT_EQ(reanchored % ranging_period, 0u);
  std::cout << "[measured] leader pushed at " << a.times[pushed_at] << " s: its estimate moves at "
            << a.times[estimate_moved] << " s, jumps at " << a.times[reanchored] << " s\n";
  EXPECT_GE(a.times[reanchored] - a.times[pushed_at], 0.2);
  double followers_before = 0.0;
  double followers_after = 0.0;
  for (std::size_t i = 1; i < a.robots.size(); ++i) {
    for (std::size_t k = pushed_at; k < a.times.size(); ++k) {
      const Pose2& pa = a.robots[i].truth[k];
      const Pose2& pb = b.robots[i].truth[k];
      const double d = std::hypot(pa.x - pb.x, pa.y - pb.y);
      if (k < reanchored) {
        followers_before = std::max(followers_before, d);
      } else if (a.times[k] < a.times[reanchored] + 5.0) {
        followers_after = std::max(followers_after, d);
      }
    }
  }
  std::cout << "[measured] followers moved " << followers_before << " m before the jump, " << followers_after
            << " m in the 5 s after it\n";
  EXPECT_LT(followers_before, 0.05);  // the leader's true 1 m jump is invisible to them
  EXPECT_GT(followers_after, 0.3);    // its estimate's jump is not
}

TEST(Faults, OneOfFourAnchorsFailingLeavesThreeAndLocalizationKeepsWorking) {
  Scenario s = short_scenario();
  s.sim.duration = 40.0;
  s.faults.anchor_failures = {{0, 10.0}};
  const Plan plan = plan_scenario(s);
  const SimResult result = simulate(s, plan);
  const RunSummary summary = summarize(s, plan, result);
  std::vector<Eigen::Vector3d> remaining(s.uwb.anchors.begin() + 1, s.uwb.anchors.end());
  for (std::size_t i = 0; i < result.robots.size(); ++i) {
    const RobotTrace& trace = result.robots[i];
    EXPECT_EQ(summary.robots[i].failed_fixes, 0u) << trace.name;
    std::vector<Eigen::Vector2d> positions;
    double squared = 0.0;
    for (const FixSample& fix : trace.fixes) {
      ASSERT_EQ(fix.status, UwbStatus::ok) << trace.name << " t = " << fix.t;
      if (fix.t < 10.0) continue;
      positions.emplace_back(fix.truth);
      squared += (fix.position - fix.truth).squaredNorm();
    }
    const double rmse = std::sqrt(squared / static_cast<double>(positions.size()));
    const double bound = crb_rmse(remaining, positions, s.uwb);
    std::cout << "[measured] " << trace.name << " on 3 anchors: UWB RMSE " << rmse << " m, CRB " << bound << " m\n";
    // ~300 fixes: within 20 % of the bound of the three remaining anchors.
    EXPECT_NEAR(rmse, bound, 0.2 * bound) << trace.name;
    EXPECT_TRUE(all_finite(trace));
    EXPECT_LT(max_of(tracking_errors(trace)), 0.3) << trace.name;
  }
  ASSERT_EQ(summary.faults.size(), 1u);
  EXPECT_EQ(summary.faults[0].kind, "anchor_failure");
  EXPECT_EQ(summary.faults[0].time_s, 10.0);
}

TEST(Faults, OneOfThreeAnchorsFailingStopsTheFixesAndTheRobotsCarryOnWithOdometry) {
  Scenario s = short_scenario();
  s.sim.duration = 30.0;
  s.uwb.anchors.resize(3);
  s.faults.anchor_failures = {{1, 10.0}};
  const Plan plan = plan_scenario(s);
  const SimResult result = simulate(s, plan);
  const RunSummary summary = summarize(s, plan, result);
  for (std::size_t i = 0; i < result.robots.size(); ++i) {
    const RobotTrace& trace = result.robots[i];
    std::size_t after = 0;
    for (const FixSample& fix : trace.fixes) {
      if (fix.t < 10.0) {
        EXPECT_EQ(fix.status, UwbStatus::ok) << trace.name << " t = " << fix.t;
      } else {
        EXPECT_EQ(fix.status, UwbStatus::too_few_ranges) << trace.name << " t = " << fix.t;
        ++after;
      }
    }
    EXPECT_EQ(after, 201u);  // 10 s … 30 s at 10 Hz
    EXPECT_EQ(summary.robots[i].failed_fixes, after) << trace.name;
    EXPECT_TRUE(all_finite(trace)) << trace.name;
    // Dead reckoning for 20 s: the error grows, but stays bounded and the robots keep going.
    const std::vector<double> error = tracking_errors(trace);
    std::cout << "[measured] " << trace.name << " on odometry alone: max tracking error " << max_of(error) << " m\n";
    EXPECT_LT(max_of(error), 1.0) << trace.name;
    EXPECT_EQ(trace.status.back(), AgentStatus::tracking) << trace.name;
    EXPECT_GT(trace.v.back(), 0.5) << trace.name;
  }
  ASSERT_EQ(summary.faults.size(), 1u);
  EXPECT_EQ(summary.faults[0].kind, "anchor_failure");
}

TEST(World, ZeroCommandStaysPut) {
  const Scenario s;  // mismatched motors, PID on
  const std::vector<Pose2> poses{{1.0, 2.0, 0.3}, {-5.0, 7.0, -2.9}};
  World world(s, {"a", "b"}, poses);
  for (int k = 0; k < 1000; ++k) world.advance(k * s.sim.dt);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(world.body(i).pose.x, poses[i].x);
    EXPECT_EQ(world.body(i).pose.y, poses[i].y);
    EXPECT_EQ(world.body(i).pose.heading, poses[i].heading);
    EXPECT_EQ(world.body(i).v, 0.0);
    EXPECT_EQ(world.body(i).omega, 0.0);
  }
}

TEST(World, PushDisplacesOnlyTheNamedRobotOnceAtItsTime) {
  Scenario s;
  s.faults.pushes = {{"b", 0.505, {0.3, -0.4}}};
  const std::vector<Pose2> poses{{1.0, 2.0, 0.3}, {-5.0, 7.0, -2.9}};
  World world(s, {"a", "b"}, poses);
  for (int k = 0; k < 100; ++k) {
    const double t = k * s.sim.dt;
    world.advance(t);
    const double now = t + s.sim.dt;
    const bool after = now >= 0.505;
    EXPECT_EQ(world.body(0).pose.x, poses[0].x);
    EXPECT_NEAR(world.body(1).pose.x, poses[1].x + (after ? 0.3 : 0.0), 1e-12) << "t = " << now;
    EXPECT_NEAR(world.body(1).pose.y, poses[1].y + (after ? -0.4 : 0.0), 1e-12) << "t = " << now;
  }
}

// Two runs compared value by value.
void expect_identical(const SimResult& a, const SimResult& b) {
  ASSERT_EQ(a.times, b.times);
  ASSERT_EQ(a.robots.size(), b.robots.size());
  for (std::size_t i = 0; i < a.robots.size(); ++i) {
    const RobotTrace& x = a.robots[i];
    const RobotTrace& y = b.robots[i];
    for (std::size_t k = 0; k < x.truth.size(); ++k) {
      ASSERT_EQ(x.truth[k].x, y.truth[k].x);
      ASSERT_EQ(x.truth[k].y, y.truth[k].y);
      ASSERT_EQ(x.estimate[k].heading, y.estimate[k].heading);
      ASSERT_EQ(x.command[k].omega, y.command[k].omega);
    }
    ASSERT_EQ(x.fixes.size(), y.fixes.size());
    for (std::size_t k = 0; k < x.fixes.size(); ++k) ASSERT_EQ(x.fixes[k].position, y.fixes[k].position);
  }
}

std::string robots_csv(const SimResult& result) {
  std::ostringstream out;
  io::write_robots_csv(out, result);
  return out.str();
}

TEST(Determinism, SameSeedSameRunAndAnotherSeedChangesTheRobots) {
  Scenario s = short_scenario();
  s.sim.duration = 10.0;
  s.uwb.loss_probability = 0.05;
  s.uwb.outlier_probability = 0.05;
  s.faults.pushes = {{"right", 5.0, {0.2, 0.0}}};
  const Plan plan = plan_scenario(s);
  const SimResult first = simulate(s, plan);
  const SimResult second = simulate(s, plan);
  expect_identical(first, second);
  EXPECT_EQ(robots_csv(first), robots_csv(second));
  EXPECT_EQ(io::summary_to_json(summarize(s, plan, first)).dump(),
            io::summary_to_json(summarize(s, plan, second)).dump());
  Scenario other = s;
  other.sim.seed = s.sim.seed + 1;
  const Plan other_plan = plan_scenario(other);
  const SimResult third = simulate(other, other_plan);
  EXPECT_NE(robots_csv(first), robots_csv(third));
  // Every robot's noise changes, not just one's.
  for (std::size_t i = 0; i < first.robots.size(); ++i) {
    EXPECT_NE(first.robots[i].fixes[1].position, third.robots[i].fixes[1].position) << first.robots[i].name;
  }
}

// The summary that summary.json carries: its keys, and its values recomputed from the trace.
TEST(Summary, JsonHasEveryDocumentedMetricWithTheTracesValues) {
  Scenario s = short_scenario();
  s.sim.duration = 30.0;
  s.faults.pushes = {{"left", 10.0, {0.0, 0.5}}};
  const Plan plan = plan_scenario(s);
  const SimResult result = simulate(s, plan);
  const nlohmann::json json = io::summary_to_json(summarize(s, plan, result));

  ASSERT_TRUE(json.contains("formation_rms_error_m"));
  EXPECT_NEAR(json["formation_rms_error_m"].get<double>(), formation_rms(result), 1e-12);
  EXPECT_EQ(json["duration_s"].get<double>(), result.times.back());

  ASSERT_EQ(json["robots"].size(), result.robots.size());
  for (std::size_t i = 0; i < result.robots.size(); ++i) {
    const nlohmann::json& r = json["robots"][i];
    const RobotTrace& trace = result.robots[i];
    for (const char* key :
         {"name", "position_rmse_m", "position_max_m", "uwb_rmse_m", "uwb_max_m", "v_rmse_mps", "omega_rmse_radps",
          "heading_rmse_rad", "estimate_rmse_m", "uwb_fixes", "uwb_failed_fixes"}) {
      EXPECT_TRUE(r.contains(key)) << key;
    }
    EXPECT_EQ(r["name"], trace.name);
    double position = 0.0, v = 0.0, omega = 0.0, uwb = 0.0, uwb_max = 0.0;
    const std::vector<double> error = tracking_errors(trace);
    for (std::size_t k = 0; k < trace.truth.size(); ++k) {
      position += error[k] * error[k];
      v += std::pow(trace.v[k] - trace.reference[k].v, 2);
      omega += std::pow(trace.omega[k] - trace.reference[k].omega, 2);
    }
    for (const FixSample& fix : trace.fixes) {
      uwb += (fix.position - fix.truth).squaredNorm();
      uwb_max = std::max(uwb_max, (fix.position - fix.truth).norm());
    }
    const double n = static_cast<double>(trace.truth.size());
    EXPECT_NEAR(r["position_rmse_m"].get<double>(), std::sqrt(position / n), 1e-12);
    EXPECT_NEAR(r["position_max_m"].get<double>(), max_of(error), 1e-12);
    EXPECT_NEAR(r["v_rmse_mps"].get<double>(), std::sqrt(v / n), 1e-12);
    EXPECT_NEAR(r["omega_rmse_radps"].get<double>(), std::sqrt(omega / n), 1e-12);
    EXPECT_NEAR(r["uwb_rmse_m"].get<double>(), std::sqrt(uwb / static_cast<double>(trace.fixes.size())), 1e-12);
    EXPECT_NEAR(r["uwb_max_m"].get<double>(), uwb_max, 1e-12);
    EXPECT_EQ(r["uwb_fixes"].get<std::size_t>(), trace.fixes.size());
  }

  // Every pair of the triangle, with its planned distance d = 10 m and its errors.
  ASSERT_EQ(json["pairs"].size(), 3u);
  for (const nlohmann::json& p : json["pairs"]) {
    for (const char* key : {"a", "b", "desired_m", "rms_error_m", "max_error_m"}) EXPECT_TRUE(p.contains(key)) << key;
    EXPECT_NEAR(p["desired_m"].get<double>(), s.formation.side, 1e-9);
    const RobotTrace& a = trace_of(result, p["a"].get<std::string>());
    const RobotTrace& b = trace_of(result, p["b"].get<std::string>());
    double sum = 0.0, worst = 0.0;
    for (std::size_t k = 0; k < result.times.size(); ++k) {
      const double e = std::hypot(a.truth[k].x - b.truth[k].x, a.truth[k].y - b.truth[k].y) -
                       std::hypot(a.reference[k].x - b.reference[k].x, a.reference[k].y - b.reference[k].y);
      sum += e * e;
      worst = std::max(worst, std::abs(e));
    }
    EXPECT_NEAR(p["rms_error_m"].get<double>(), std::sqrt(sum / static_cast<double>(result.times.size())), 1e-12);
    EXPECT_NEAR(p["max_error_m"].get<double>(), worst, 1e-12);
  }

  // Wheel step responses with and without PID, and the paper's steady-state targets (docs/design.md, defect 8).
  for (const char* axis : {"linear", "angular"}) {
    const nlohmann::json& step = json["step_responses"][axis];
    for (const char* mode : {"with_pid", "without_pid"}) {
      for (const char* key : {"overshoot_percent", "steady_state_error", "rose", "settled"}) {
        EXPECT_TRUE(step[mode].contains(key)) << axis << " " << mode << " " << key;
      }
      // A time that does not exist (never rose, never settled) is left out rather than written as null.
      EXPECT_EQ(step[mode].contains("rise_time_s"), step[mode]["rose"].get<bool>()) << axis << " " << mode;
      EXPECT_EQ(step[mode].contains("settling_time_s"), step[mode]["settled"].get<bool>()) << axis << " " << mode;
    }
    EXPECT_LT(step["with_pid"]["steady_state_error"].get<double>(),
              step["without_pid"]["steady_state_error"].get<double>())
        << axis;
  }
  EXPECT_LE(json["step_responses"]["linear"]["with_pid"]["steady_state_error"].get<double>(), 0.03);
  EXPECT_LE(json["step_responses"]["angular"]["with_pid"]["steady_state_error"].get<double>(), deg_to_rad(0.01));

  // The push and its recovery time.
  ASSERT_EQ(json["faults"].size(), 1u);
  const nlohmann::json& fault = json["faults"][0];
  for (const char* key : {"kind", "description", "time_s", "peak_error_m", "recovered"}) {
    EXPECT_TRUE(fault.contains(key)) << key;
  }
  EXPECT_EQ(fault.contains("recovery_time_s"), fault["recovered"].get<bool>());
  EXPECT_EQ(fault["kind"], "push");
  EXPECT_EQ(fault["time_s"].get<double>(), 10.0);
}

TEST(Summary, RobotsCsvHasTheRequiredColumnsAndOneRowPerRobotPerSample) {
  Scenario s = short_scenario();
  s.sim.duration = 5.0;
  const Plan plan = plan_scenario(s);
  const SimResult result = simulate(s, plan);
  std::istringstream csv(robots_csv(result));
  std::string header;
  std::getline(csv, header);
  const std::string required =
      "t,robot,x_ref,y_ref,heading_ref,v_ref,omega_ref,x,y,heading,v,omega,v_left,v_right,x_est,y_est,heading_est";
  EXPECT_EQ(header.rfind(required, 0), 0u) << header;
  std::vector<std::string> rows;
  for (std::string line; std::getline(csv, line);) rows.push_back(line);
  ASSERT_EQ(rows.size(), result.times.size() * result.robots.size());
  // A row in the middle holds the trace's values, in the header's order, exactly (shortest round trip).
  const std::size_t k = result.times.size() / 2;
  const std::size_t robot = 1;
  std::vector<std::string> cells;
  std::stringstream row(rows[k * result.robots.size() + robot]);
  for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
  ASSERT_GE(cells.size(), 17u);
  const RobotTrace& trace = result.robots[robot];
  EXPECT_EQ(cells[1], trace.name);
  const std::vector<double> expected{result.times[k],        trace.reference[k].x,
                                     trace.reference[k].y,   trace.reference[k].heading,
                                     trace.reference[k].v,   trace.reference[k].omega,
                                     trace.truth[k].x,       trace.truth[k].y,
                                     trace.truth[k].heading, trace.v[k],
                                     trace.omega[k],         trace.wheels[k].left,
                                     trace.wheels[k].right,  trace.estimate[k].x,
                                     trace.estimate[k].y,    trace.estimate[k].heading};
  for (std::size_t c = 0; c < expected.size(); ++c) {
    const std::size_t column = c == 0 ? 0 : c + 1;
    EXPECT_EQ(std::stod(cells[column]), expected[c]) << "column " << column;
  }
}

}  // namespace
}  // namespace formation
