#pragma once
// Where a robot's agent reads its planned motion. The agent never sees a Plan: the single-process
// simulator and the DDS nodes hand it one robot of a Plan (PlanReference, sim/plan_reference.hpp);
// another planner, or a recorded trajectory, can stand in.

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

}  // namespace formation
