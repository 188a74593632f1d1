#pragma once
// Where a robot's agent reads its planned motion. The single-process simulator and the DDS nodes hand it
// one robot of a Plan (PlanReference); another planner, or a recorded trajectory, can stand in.

#include <cstddef>

#include "formation/planning/plan.hpp"
#include "formation/planning/trajectory.hpp"

namespace formation {

class ReferenceSource {
 public:
  virtual ~ReferenceSource() = default;
  /// The robot's planned reference at time t; after the plan's end, at rest at its final pose.
  [[nodiscard]] virtual ReferenceState reference(double t) const = 0;
  /// The planned motion of the robot's frame at time t (what it tells its own followers).
  [[nodiscard]] virtual FrameMotion frame_motion(double t) const = 0;
  /// s, when the plan ends.
  [[nodiscard]] virtual double duration() const = 0;
};

/// Robot `robot` of `plan`, which must outlive it.
class PlanReference final : public ReferenceSource {
 public:
  PlanReference(const Plan& plan, std::size_t robot) : plan_(plan), robot_(robot) {}
  PlanReference(Plan&&, std::size_t) = delete;  // it would dangle

  [[nodiscard]] ReferenceState reference(double t) const override { return reference_at(plan_, robot_, t); }
  [[nodiscard]] FrameMotion frame_motion(double t) const override { return frame_motion_at(plan_, robot_, t); }
  [[nodiscard]] double duration() const override { return plan_.leader.duration(); }

 private:
  const Plan& plan_;
  std::size_t robot_;
};

}  // namespace formation
