#pragma once
// What a robot's agent is doing at a step, in a header of its own: the run's observers and outputs
// record it without depending on the agent.

#include <string>

#include "formation/core/enum_names.hpp"

namespace formation {

enum class AgentStatus {
  tracking,            ///< following a fresh reference
  holding,             ///< the plan is over: at rest at the goal
  parent_lost,         ///< no parent state for longer than the timeout: braking to a stop, then holding
  waiting_for_parent,  ///< no parent state received yet
};

[[nodiscard]] std::string to_string(AgentStatus status);

/// robots.csv's status names: leader_lost and waiting_for_leader are kept for its readers
/// (docs/design.md, "Names kept for compatibility").
inline constexpr EnumName<AgentStatus> kAgentStatusNames[]{{AgentStatus::tracking, "tracking"},
                                                           {AgentStatus::holding, "holding"},
                                                           {AgentStatus::parent_lost, "leader_lost"},
                                                           {AgentStatus::waiting_for_parent, "waiting_for_leader"}};

}  // namespace formation
