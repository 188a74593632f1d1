#include "formation/sim/run_observer.hpp"

#include <algorithm>

namespace formation {

TraceRecorder::TraceRecorder(const std::vector<std::string>& names) {
  result_.robots.resize(names.size());
  for (std::size_t i = 0; i < names.size(); ++i) result_.robots[i].name = names[i];
}

void TraceRecorder::on_fix(std::size_t robot, const FixSample& fix) { result_.robots[robot].fixes.push_back(fix); }

void RobotTrace::push(const RobotSample& sample) {
  reference.push_back(sample.reference);
  truth.push_back(sample.truth);
  v.push_back(sample.v);
  omega.push_back(sample.omega);
  wheels.push_back(sample.wheels);
  estimate.push_back(sample.estimate);
  command.push_back(sample.command);
  status.push_back(sample.status);
  lookahead.push_back(sample.lookahead);
  safety.push_back(sample.safety);
  safety_change.push_back(sample.safety_change);
}

void TraceRecorder::on_step(std::size_t, double t, const std::vector<RobotSample>& robots) {
  result_.times.push_back(t);
  for (std::size_t i = 0; i < robots.size(); ++i) result_.robots[i].push(robots[i]);
}

void replay(const SimResult& result, RunObserver& observer) {
  std::vector<std::size_t> next_fix(result.robots.size(), 0);
  std::vector<RobotSample> steps(result.robots.size());
  for (std::size_t k = 0; k < result.times.size(); ++k) {
    const double t = result.times[k];
    for (std::size_t i = 0; i < result.robots.size(); ++i) {
      const std::vector<FixSample>& fixes = result.robots[i].fixes;
      for (; next_fix[i] < fixes.size() && fixes[next_fix[i]].t <= t; ++next_fix[i])
        observer.on_fix(i, fixes[next_fix[i]]);
      steps[i] = result.robots[i].sample(k);
    }
    observer.on_step(k, t, steps);
  }
}

void ObserverList::on_fix(std::size_t robot, const FixSample& fix) {
  for (RunObserver* observer : observers_) observer->on_fix(robot, fix);
}

void ObserverList::on_measurements(std::size_t robot, double t, const std::optional<WheelSpeeds>& odometry,
                                   std::span<const RangeMeasurement> ranges) {
  for (RunObserver* observer : observers_) observer->on_measurements(robot, t, odometry, ranges);
}

void ObserverList::on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) {
  for (RunObserver* observer : observers_) observer->on_step(k, t, robots);
}

std::size_t ObserverList::step_parts(std::size_t k, double t, const std::vector<RobotSample>& robots) {
  return parts_.ask(observers_, k, t, robots);
}

std::size_t StepParts::ask(const std::vector<RunObserver*>& observers, std::size_t k, double t,
                           const std::vector<RobotSample>& robots) {
  ends_.clear();
  std::size_t end = 0;
  for (RunObserver* observer : observers) {
    const std::size_t parts = observer->step_parts(k, t, robots);
    if (parts == 0) continue;
    end += parts;
    ends_.emplace_back(end, observer);
  }
  return end;
}

void StepParts::run(std::size_t part) const {
  const auto owner = std::upper_bound(ends_.begin(), ends_.end(), part,
                                      [](std::size_t p, const auto& entry) { return p < entry.first; });
  if (owner == ends_.end()) return;  // beyond the last ask's parts: nobody's
  const std::size_t begin = owner == ends_.begin() ? 0 : std::prev(owner)->first;
  owner->second->on_step_part(part - begin);
}

}  // namespace formation
