#include "formation/sim/simulator.hpp"

#include <algorithm>
#include <array>
#include <cstddef>
#include <limits>
#include <memory>
#include <new>
#include <optional>
#include <span>
#include <type_traits>

#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include "formation/core/proximity.hpp"
#include "formation/control/reference_source.hpp"
#include "formation/control/tracking.hpp"

namespace formation {

namespace {

// Below this many robots a step is too short to share between threads.
constexpr std::size_t kParallelFrom = 64;

// The World's kernels step robots in ranges of this many: long enough for full vectors, short enough to
// share between threads and to stay in cache; as many as kParallelFrom, so that a formation shared
// between threads is also split into ranges.
constexpr std::size_t kChunk = kParallelFrom;

// A fork-join team of threads for one run's steps: run(count, task) calls task(i) for every i in [0, count),
// each once, on a oneTBB task arena of the team's size (the caller's thread one of them), and returns when
// every task has. The static partitioner gives thread m of n the m-th of n blocks of tasks in every run, so
// that a robot's range is stepped on the same core every step and its state stays in that core's caches.
class Team {
 public:
  explicit Team(int size) : arena_(size) {}

  template <class Task>
  void run(std::size_t count, Task& task) {
    arena_.execute([&] {
      tbb::parallel_for(
          tbb::blocked_range<std::size_t>(0, count),
          [&](const tbb::blocked_range<std::size_t>& range) {
            for (std::size_t i = range.begin(); i != range.end(); ++i) task(i);
          },
          tbb::static_partitioner());
    });
  }

 private:
  tbb::task_arena arena_;
};

// The robots by depth in the tree of parents, each level in plan order: a level's robots act at the
// same time, after their parents.
std::vector<std::vector<std::size_t>> levels_of(const Plan& plan) {
  std::vector<std::vector<std::size_t>> levels;
  std::vector<std::size_t> depths(plan.robots.size(), 0);
  for (std::size_t i = 0; i < plan.robots.size(); ++i) {
    // Each robot comes after its parent.
    const std::optional<std::size_t> parent = plan.parent_of(i);
    const std::size_t depth = parent ? depths[*parent] + 1 : 0;
    depths[i] = depth;
    if (levels.size() <= depth) levels.resize(depth + 1);
    levels[depth].push_back(i);
  }
  return levels;
}

// When each robot's radio stops sending (faults.silences): never, unless silenced.
std::vector<double> silent_from(const Scenario& scenario, const Plan& plan) {
  std::vector<double> from(plan.robots.size(), std::numeric_limits<double>::infinity());
  for (const SilenceFault& silence : scenario.faults.silences) {
    double& when = from[plan.index_of(silence.robot).value()];  // scenario validation names only its robots
    when = std::min(when, silence.time);
  }
  return from;
}

std::vector<std::string> robot_names(const Plan& plan) {
  std::vector<std::string> names;
  for (const RobotPlan& robot : plan.robots) names.push_back(robot.name);
  return names;
}

// The team that steps `robots` robots on `threads` threads (0: every processor this process may run on,
// oneTBB's default concurrency); none for one thread or a formation too small to share. More threads than
// processors only wait for each other: the team is capped there.
std::unique_ptr<Team> team_for(std::size_t robots, int threads) {
  const int processors = std::max(1, tbb::info::default_concurrency());
  const int size = threads > 0 ? std::min(threads, processors) : processors;
  if (robots < kParallelFrom || size <= 1) return nullptr;
  return std::make_unique<Team>(size);
}

// One robot of the plan as its agent reads it, with the frames of every robot that has followers made
// once per broadcast step for all of them: asked robot by robot, a deep chain's frames would each be made
// again from the leader down. A tree's are those the step's planned references were made from (`sampler`
// at t), read into one array, rather than made a second time (parent_frames_at). A flat formation's one
// parent is the leader: its frame alone (the same bits), as every robot's would cost O(robots) a broadcast.
class SharedFrames {
 public:
  explicit SharedFrames(const Plan& plan)
      : plan_(plan), flat_(plan.flat()), frames_(plan.robots.size()) {}
  void update(double t, const PlanSampler& sampler) {
    if (flat_) {
      if (!frames_.empty()) frames_[0] = frame_motion_at(plan_, 0, t);
    } else if (!sampler.parent_frames(frames_)) {
      frames_ = parent_frames_at(plan_, t);
    }
    time_ = t;
  }
  [[nodiscard]] FrameMotion at(std::size_t robot, double t) const {
    return t == time_ ? frames_[robot] : frame_motion_at(plan_, robot, t);
  }

 private:
  const Plan& plan_;
  bool flat_;  // every follower follows the leader
  std::vector<FrameMotion> frames_;
  double time_{-1.0};
};

class SharedReference final : public ReferenceSource {
 public:
  SharedReference(const Plan& plan, std::size_t robot, const SharedFrames& frames)
      : plan_(plan), robot_(robot), frames_(frames) {}
  [[nodiscard]] ReferenceState reference(double t) const override { return reference_at(plan_, robot_, t); }
  [[nodiscard]] FrameMotion frame_motion(double t) const override { return frames_.at(robot_, t); }
  [[nodiscard]] double duration() const override { return plan_.leader.duration(); }

 private:
  const Plan& plan_;
  std::size_t robot_;
  const SharedFrames& frames_;
};

// One run, set up before its first step: the world, one agent per robot on its plan reference, who
// hears whom. Each robot's work depends only on its own state and its parent's broadcast, and every
// robot's random draws are counter-based (the World's): the bytes are the same whatever the number of threads.
class ClosedLoop {
 public:
  ClosedLoop(const Scenario& scenario, const Plan& plan, int threads)
      : names_(robot_names(plan)),
        starts_(initial_poses(plan)),
        world_(scenario, names_, starts_),
        times_(run_duration(scenario, plan), scenario.sim.dt),
        period_(ranging_period(scenario)),
        broadcast_period_(broadcast_period(scenario)),
        levels_(levels_of(plan)),
        flat_(plan.robots.size() > 1 && plan.flat()),
        children_(plan.robots.size()),
        parents_(plan.robots.size()),
        parent_motion_(plan.robots.size()),
        sent_(plan.robots.size()),
        silent_from_(silent_from(scenario, plan)),
        team_(team_for(plan.robots.size(), threads)),
        frames_(plan),
        samples_(plan.robots.size()),
        fixes_(plan.robots.size()),
        statuses_(plan.robots.size()),
        odometry_(plan.robots.size()),
        ranges_(plan.robots.size()),
        sampler_(plan),
        gains_(scenario.agent().control.gains),
        safety_(scenario.safety.enabled && plan.robots.size() > 1),
        sensing_radius_(scenario.safety.sensing_radius) {
    if (safety_) {
      heard_.resize(plan.robots.size());
      where_.resize(plan.robots.size());
      nearby_.resize(plan.robots.size());
    }
    const auto agent_params = std::make_shared<const AgentParams>(scenario.agent());
    references_.reserve(plan.robots.size());  // the agents hold references to them
    agents_.reserve(plan.robots.size());
    for (std::size_t i = 0; i < plan.robots.size(); ++i) {
      references_.emplace_back(plan, i, frames_);
      const std::optional<OffsetSchedule> offset = i == 0 ? std::nullopt : std::optional(plan.robots[i].offsets());
      agents_.emplace_back(agent_params, names_[i], references_[i], starts_[i], offset);
      parents_[i] = plan.parent_of(i);
      if (parents_[i]) children_[*parents_[i]].push_back(i);
    }
  }

  // A step is two parallel regions, whatever the team: the world advanced to it, its sensing and its
  // planned references (one task per range of robots) with the observers' parts of the step before, and
  // then the agents' acts, one region per level of the tree. What is left between them is serial: the
  // observers' calls, the leader's act, the step's faults and the plan's leader sample.
  void run(RunObserver& observer, const std::function<void(double)>& progress) {
    const std::size_t progress_every = std::max<std::size_t>(1, times_.size() / 100);
    if (!times_.empty()) advance_and_sense(0, 0, observer);
    for (std::size_t k = 0; k < times_.size(); ++k) {
      const double t = times_[k];
      const bool ranging = ranging_at(k);
      hand_measurements(k, t, ranging, observer);
      const bool sending = broadcasts_at(k, broadcast_period_);
      // Fused unless the advance needs every robot's act first: the safety filters hear each other after
      // a ranging step's acts, a push moves a robot after every robot's advance, and the last step has none.
      if (flat_ && k + 1 < times_.size() && !(ranging && safety_) && !world_.push_due(t)) {
        act_and_advance(k, sending);
        const std::size_t parts = observer.step_parts(k, t, samples_);
        for_each_task(parts, [&](std::size_t part) { observer.on_step_part(part); });
      } else {
        act(t, sending);
        if (ranging && safety_) hear_neighbors(t);
        const std::size_t parts = observer.step_parts(k, t, samples_);
        if (k + 1 < times_.size()) {
          advance_and_sense(k + 1, parts, observer);
        } else {
          for (std::size_t part = 0; part < parts; ++part) observer.on_step_part(part);
        }
      }
      observer.on_step(k, t, samples_);
      if (progress && k % progress_every == 0) progress(static_cast<double>(k) / static_cast<double>(times_.size()));
    }
    if (progress) progress(1.0);
  }

 private:
  [[nodiscard]] std::size_t robots() const noexcept { return agents_.size(); }
  [[nodiscard]] bool ranging_at(std::size_t k) const noexcept { return k % period_ == 0; }

  // Calls task(i) for i in [0, count): on the team, if any (each task writes only its own robots' or parts'
  // state, so any order gives the same bits), a serial loop otherwise.
  template <class Task>
  void for_each_task(std::size_t count, Task task) {
    if (!team_) {
      for (std::size_t i = 0; i < count; ++i) task(i);
      return;
    }
    team_->run(count, task);
  }

  // Calls work(begin, end) for consecutive ranges of at most kChunk robots covering [0, count), as tasks.
  template <class Work>
  void for_each_chunk(std::size_t count, Work work) {
    for_each_task((count + kChunk - 1) / kChunk,
                  [&](std::size_t c) { work(c * kChunk, std::min(count, (c + 1) * kChunk)); });
  }

  // The world advanced from step k − 1 to step k (from the second step), and step k's encoders, UWB fixes
  // (on a ranging step) and planned references; with them the observers' `parts` of step k − 1. A step
  // whose World::apply_faults pushes a robot advances every robot first, then pushes, then senses; the other
  // steps' apply_faults only counts the step, which advancing does not read, so it comes first.
  void advance_and_sense(std::size_t k, std::size_t parts, RunObserver& observer) {
    const double t = times_[k];
    bool advance = k > 0;
    const std::size_t chunks = (robots() + kChunk - 1) / kChunk;
    const auto range = [&](std::size_t c) { return std::pair(c * kChunk, std::min(robots(), (c + 1) * kChunk)); };
    if (advance) {
      const double before = times_[k - 1];
      if (world_.push_due(before)) {
        for_each_task(chunks + parts, [&](std::size_t task) {
          if (task >= chunks) return observer.on_step_part(task - chunks);
          const auto [begin, end] = range(task);
          world_.advance_robots(begin, end);
        });
        parts = 0;
        advance = false;
      }
      world_.apply_faults(before);
    }
    sampler_.prepare(t);
    for_each_task(chunks + parts, [&](std::size_t task) {
      if (task >= chunks) return observer.on_step_part(task - chunks);
      const auto [begin, end] = range(task);
      sense_chunk(k, advance, begin, end);
    });
  }

  // Robots [begin, end) advanced to step k (if `advance`), then their encoders (from the second step), UWB
  // fixes (on a ranging step) and planned references at step k (PlanSampler::prepare made for it).
  void sense_chunk(std::size_t k, bool advance, std::size_t begin, std::size_t end) {
    const double t = times_[k];
    if (advance) world_.advance_robots(begin, end);
    if (k > 0) {
      world_.odometry(begin, end, std::span(odometry_).subspan(begin, end - begin));
      RobotAgent::on_odometry(std::span(agents_).subspan(begin, end - begin),
                              std::span(odometry_).subspan(begin, end - begin), t - times_[k - 1]);
    }
    if (ranging_at(k)) {
      world_.ranges(begin, end, t, std::span(ranges_).subspan(begin, end - begin));
      RobotAgent::on_ranges(std::span(agents_).subspan(begin, end - begin),
                            std::span(ranges_).subspan(begin, end - begin),
                            std::span(statuses_).subspan(begin, end - begin));
      for (std::size_t i = begin; i < end; ++i) {
        const Pose2 truth = world_.motion(i).pose;
        fixes_[i] = {t, statuses_[i], agents_[i].last_fix().position, {truth.x, truth.y}};
      }
    }
    sampler_.fill(begin, end);
  }

  // Step k's acts and the advance to step k + 1 in one region, for a formation whose followers all follow
  // the leader (flat_): the leader acts first, alone; then each task acts on the followers of its range of
  // robots and at once advances and senses the same robots, whose agents and World arrays are still in its
  // core's caches, where two regions would stream every robot's state from memory twice. The results are
  // advance_and_sense's after act's: a robot's advance reads only its own act, and apply_faults (no push
  // due: run() checks) only counts the step, which the acts do not read.
  void act_and_advance(std::size_t k, bool sending) {
    const double t = times_[k];
    const std::vector<ReferenceState>& planned = sampler_.references();  // at t until a range's fill
    if (sending) frames_.update(t, sampler_);
    act_chunk(t, sending, planned, levels_[0], 0, 1);
    world_.apply_faults(t);
    sampler_.prepare(times_[k + 1]);
    const std::vector<std::size_t>& followers = levels_[1];  // robot i at place i − 1
    for_each_chunk(robots(), [&](std::size_t begin, std::size_t end) {
      act_chunk(t, sending, planned, followers, std::max<std::size_t>(begin, 1) - 1, end - 1);
      sense_chunk(k + 1, true, begin, end);
    });
  }

  // Step k's encoders (from the second step) and, on a ranging step, the UWB fixes, handed on.
  void hand_measurements(std::size_t k, double t, bool ranging, RunObserver& observer) {
    const std::span<const RangeMeasurement> none;
    for (std::size_t i = 0; i < robots(); ++i) {
      observer.on_measurements(i, t, k > 0 ? std::optional(odometry_[i]) : std::nullopt,
                               ranging ? std::span<const RangeMeasurement>(ranges_[i]) : none);
    }
    if (!ranging) return;
    for (std::size_t i = 0; i < robots(); ++i) observer.on_fix(i, fixes_[i]);
  }

  // Every agent's command, parents before their children: a parent broadcasts what it just decided.
  // The extrapolation of robot i's parent made once this step for all its followers, if any.
  [[nodiscard]] const RobotAgent::ParentMotion* sibling_motion(std::size_t i) const {
    if (!parents_[i]) return nullptr;
    const std::optional<RobotAgent::ParentMotion>& motion = parent_motion_[*parents_[i]];
    return motion ? &*motion : nullptr;
  }

  void act(double t, bool sending) {
    const std::vector<ReferenceState>& planned = sampler_.references();  // advance_and_sense's, at t
    if (sending) frames_.update(t, sampler_);
    for (const std::vector<std::size_t>& level : levels_) {
      const auto work = [&](std::size_t begin, std::size_t end) { act_chunk(t, sending, planned, level, begin, end); };
      if (level.size() >= kParallelFrom) {
        for_each_chunk(level.size(), work);
      } else {
        work(0, level.size());
      }
    }
  }

  // Robots level[begin, end) act: each its reference, then the Kanayama law for all of them at once (one
  // SIMD kernel, the same bits as robot by robot), then each the rest of its step. At most kChunk robots (a
  // chunk, or a level smaller than one): their working arrays are the task's own, on its stack, where they
  // stay in cache; a robot's Step is made in place by begin_act, without being zeroed or copied first.
  void act_chunk(double t, bool sending, const std::vector<ReferenceState>& planned,
                 const std::vector<std::size_t>& level, std::size_t begin, std::size_t end) {
    static_assert(std::is_trivially_destructible_v<RobotAgent::Step> && kParallelFrom <= kChunk);
    alignas(RobotAgent::Step) std::byte storage[kChunk * sizeof(RobotAgent::Step)];
    RobotAgent::Step* steps[kChunk];
    std::array<ReferenceState, kChunk> references;
    std::array<Pose2, kChunk> estimates;
    std::array<VelocityCommand, kChunk> commands;
    std::array<std::size_t, kChunk> tracked;
    const std::size_t size = end - begin;
    std::size_t count = 0;
    for (std::size_t j = 0; j < size; ++j) {
      const std::size_t i = level[begin + j];
      // The parent's broadcast of this step, heard here rather than by the parent's act for all its followers
      // in turn, a pass over them on one thread; its first follower heard it there (parent_motion_).
      if (const std::optional<std::size_t> parent = parents_[i];
          parent && sent_[*parent] && i != children_[*parent].front()) {
        static_cast<void>(agents_[i].on_parent_state(*sent_[*parent]));
      }
      void* const place = storage + j * sizeof(RobotAgent::Step);
      steps[j] = new (place) RobotAgent::Step(agents_[i].begin_act(t, sibling_motion(i)));
      const RobotAgent::Step& step = *steps[j];
      if (!step.tracking) continue;
      references[count] = step.tracking->reference;
      estimates[count] = step.tracking->estimate;
      tracked[count++] = j;
    }
    kanayama_controls(std::span(references).first(count), std::span(estimates).first(count), gains_,
                      std::span(commands).first(count));
    for (std::size_t c = 0; c < count; ++c) steps[tracked[c]]->output.command = commands[c];
    for (std::size_t j = begin; j < end; ++j) {
      const std::size_t i = level[j];
      const AgentOutput output = agents_[i].finish_act(t, *steps[j - begin]);
      world_.set_command(i, output.command);
      if (!children_[i].empty()) {
        sent_[i].reset();
        if (sending && t < silent_from_[i]) {
          // After finish_act(t), as RobotAgent::broadcast requires: a follower hands on the reference it tracked.
          sent_[i] = agents_[i].broadcast(t);
          static_cast<void>(agents_[children_[i].front()].on_parent_state(*sent_[i]));
        }
        // Its followers' extrapolation of its state, made once for all of them (each checks it is theirs).
        parent_motion_[i] = agents_[children_[i].front()].parent_motion(t);
      }
      const World::Motion body = world_.motion(i);
      samples_[i] = {planned[i],
                     body.pose,
                     body.v,
                     body.omega,
                     body.wheels,
                     agents_[i].estimate(),
                     output.command,
                     output.status,
                     output.lookahead,
                     output.safety,
                     output.safety_change};
    }
  }

  // Every robot's broadcast for the safety filters, heard by the robots within safety.sensing_radius of
  // it (the nearest kMaxSafetyNeighbors), at the UWB rate.
  void hear_neighbors(double t) {
    for_each_chunk(robots(), [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        heard_[i] = agents_[i].neighbor_state(t);
        where_[i] = {heard_[i].pose.x, heard_[i].pose.y};
      }
    });
    hearing_.within(where_, sensing_radius_, pairs_);
    for (std::vector<HeardFrom>& near : nearby_) near.clear();
    // A silenced robot still hears the others; nobody hears it.
    for (const PointPair& pair : pairs_) {
      if (t < silent_from_[pair.b]) nearby_[pair.a].push_back({pair.b, pair.distance});
      if (t < silent_from_[pair.a]) nearby_[pair.b].push_back({pair.a, pair.distance});
    }
    for_each_chunk(robots(), [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        std::vector<HeardFrom>& near = nearby_[i];
        keep_nearest(near, sensing_radius_);
        for (const HeardFrom& heard : near) agents_[i].on_neighbor_state(heard.id, heard_[heard.id]);
      }
    });
  }

  std::vector<std::string> names_;
  std::vector<Pose2> starts_;
  World world_;
  TimeGrid times_;
  std::size_t period_;
  std::size_t broadcast_period_;  // control steps from one of a parent's broadcasts to the next
  std::vector<std::vector<std::size_t>> levels_;
  bool flat_;  // levels_ is {0}, {1, …, n − 1}: every follower follows the leader (act_and_advance)
  std::vector<std::vector<std::size_t>> children_;
  std::vector<std::optional<std::size_t>> parents_;
  std::vector<std::optional<RobotAgent::ParentMotion>> parent_motion_;  // by parent, for its followers' act
  std::vector<std::optional<FrameBroadcast>> sent_;  // by parent: its broadcast of this step, if it sent one
  std::vector<double> silent_from_;  // s: when each robot's radio stops sending
  std::unique_ptr<Team> team_;  // none: one thread
  SharedFrames frames_;
  std::vector<SharedReference> references_;
  std::vector<RobotAgent> agents_;
  std::vector<RobotSample> samples_;
  std::vector<FixSample> fixes_;
  std::vector<UwbStatus> statuses_;  // each robot's fix status at a ranging step
  std::vector<WheelSpeeds> odometry_;                  // each robot's encoders at this step
  std::vector<std::vector<RangeMeasurement>> ranges_;  // and its ranges at a ranging step
  PlanSampler sampler_;
  TrackingGains gains_;  // every agent's Kanayama gains, for the law over many robots at once
  bool safety_;
  double sensing_radius_;
  std::vector<NeighborState> heard_;
  std::vector<Eigen::Vector2d> where_;
  NeighborPairs hearing_{0.5};  // m of slack: the Verlet list is rebuilt when a robot has moved 0.25 m
  std::vector<PointPair> pairs_;
  std::vector<std::vector<HeardFrom>> nearby_;
};

}  // namespace

void simulate(const Scenario& scenario, const Plan& plan, RunObserver& observer,
              const std::function<void(double)>& progress, int threads, double max_samples) {
  require_runnable(scenario, plan, max_samples);
  ClosedLoop loop(scenario, plan, threads);
  loop.run(observer, progress);
}

SimResult simulate(const Scenario& scenario, const Plan& plan, const std::function<void(double)>& progress, int threads,
                   double max_samples) {
  TraceRecorder recorder(robot_names(plan));
  simulate(scenario, plan, recorder, progress, threads, max_samples);
  return std::move(recorder.result());
}

}  // namespace formation
