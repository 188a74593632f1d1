#pragma once
// One robot of a Plan as the ReferenceSource its agent reads: the plan stays on this side of the agent,
// which never sees it.

#include <cstddef>

#include "formation/control/reference_source.hpp"
#include "formation/planning/plan.hpp"

namespace formation {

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
