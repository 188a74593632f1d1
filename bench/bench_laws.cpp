// The tracking laws' cost: one evaluation of each law's pure function (Kanayama on a pose error; the
// pursuit laws on the 61-point reference path the agent hands them), and one RobotAgent::act of the
// default scenario's leader and first follower under each law, the path's upkeep included. Items are
// evaluations. Built, not run, by the tests.

#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <optional>
#include <vector>

#include "formation/control/pursuit.hpp"
#include "formation/control/robot_agent.hpp"
#include "formation/control/tracking.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/plan_reference.hpp"
#include "formation/sim/scenario.hpp"

namespace {

using namespace formation;

constexpr int kPoses = 64;  // robots' poses cycled through, so that no branch is learnt for one input

// Poses scattered within half a metre and 0.3 rad of a reference moving along +x on an arc of radius 20 m.
std::vector<Pose2> poses() {
  std::vector<Pose2> out;
  for (int k = 0; k < kPoses; ++k)
    out.push_back({5.0 + 0.5 * std::sin(k), 0.5 * std::cos(3.0 * k), 0.3 * std::sin(7.0 * k)});
  return out;
}

// Times `law(pose)` over the poses in turn.
template <class Law>
void time_over_poses(benchmark::State& state, const Law& law) {
  const std::vector<Pose2> at = poses();
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(law(at[k]));
    k = (k + 1) % at.size();
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_Kanayama(benchmark::State& state) {
  ReferenceState reference;
  reference.x = 5.0;
  reference.v = 1.0;
  reference.omega = 0.05;
  const TrackingGains gains;
  time_over_poses(state, [&](const Pose2& pose) { return kanayama_control(reference, pose, gains); });
}
BENCHMARK(BM_Kanayama);

void BM_Pursuit(benchmark::State& state, TrackingLaw law) {
  // The agent's window: 2 s behind and 4 s ahead every 0.1 s, at 1 m/s on an arc of radius 20 m.
  std::vector<Eigen::Vector2d> path;
  for (int j = -20; j <= 40; ++j) {
    const double a = (5.0 + 0.1 * j) / 20.0;
    path.emplace_back(20.0 * std::sin(a), 20.0 * (1.0 - std::cos(a)));
  }
  PursuitInput input;
  input.path = path;
  input.now = 20;
  input.reference_speed = 1.0;
  input.speed = 1.0;
  const PursuitParams params;
  time_over_poses(state, [&](const Pose2& pose) { return pursuit_control(law, params, pose, input); });
}
BENCHMARK_CAPTURE(BM_Pursuit, pure_pursuit, TrackingLaw::pure_pursuit);
BENCHMARK_CAPTURE(BM_Pursuit, regulated_pure_pursuit, TrackingLaw::regulated_pure_pursuit);

// One act() per iteration at successive control steps, wrapping round at the plan's end. A follower acts
// on a broadcast of its planned parent every 10th step (as at control.broadcast_rate: 10).
void BM_AgentAct(benchmark::State& state, TrackingLaw law, bool follower) {
  Scenario scenario;
  scenario.control.law = law;
  const Plan plan = plan_scenario(scenario);
  const std::size_t robot = follower ? 1 : 0;
  const PlanReference reference(plan, robot);
  const ReferenceState start = reference.reference(0.0);
  const AgentParams params = scenario.agent();
  std::optional<RobotAgent> agent;
  const auto agent_at_start = [&] {
    agent.emplace(params, plan.robots[robot].name, reference, Pose2{start.x, start.y, start.heading},
                  follower ? std::optional(plan.robots[robot].offset) : std::nullopt);
  };
  agent_at_start();
  const PlanReference parent(plan, 0);
  double t = 0.0;
  int step = 0;
  for (auto _ : state) {
    if (follower && step % 10 == 0) {
      const FrameMotion m = parent.frame_motion(t);
      static_cast<void>(agent->on_parent_state(
          {t, {m.position.x(), m.position.y(), m.heading}, m.velocity.norm(), m.omega, 0.0, m.alpha}));
    }
    benchmark::DoNotOptimize(agent->act(t));
    t += params.dt;
    ++step;
    if (t > plan.leader.duration()) {
      state.PauseTiming();
      agent_at_start();
      t = 0.0;
      step = 0;
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK_CAPTURE(BM_AgentAct, leader_kanayama, TrackingLaw::kanayama, false);
BENCHMARK_CAPTURE(BM_AgentAct, leader_pure_pursuit, TrackingLaw::pure_pursuit, false);
BENCHMARK_CAPTURE(BM_AgentAct, leader_regulated_pure_pursuit, TrackingLaw::regulated_pure_pursuit, false);
BENCHMARK_CAPTURE(BM_AgentAct, follower_kanayama, TrackingLaw::kanayama, true);
BENCHMARK_CAPTURE(BM_AgentAct, follower_pure_pursuit, TrackingLaw::pure_pursuit, true);
BENCHMARK_CAPTURE(BM_AgentAct, follower_regulated_pure_pursuit, TrackingLaw::regulated_pure_pursuit, true);

}  // namespace

BENCHMARK_MAIN();
