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

enum class SafetyAction {
  none,      ///< the nominal command was already safe: returned unchanged, bit for bit
  adjusted,  ///< changed as little as possible to keep every constraint
  blocked,   ///< no command keeps every constraint: brake to a stop
};

inline constexpr EnumName<SafetyAction> kSafetyActionNames[]{
    {SafetyAction::none, "none"}, {SafetyAction::adjusted, "adjusted"}, {SafetyAction::blocked, "blocked"}};

/// robots.csv's status names: leader_lost and waiting_for_leader are kept for its readers
/// (docs/design.md, "Names kept for compatibility").
inline constexpr EnumName<AgentStatus> kAgentStatusNames[]{{AgentStatus::tracking, "tracking"},
                                                           {AgentStatus::holding, "holding"},
                                                           {AgentStatus::parent_lost, "leader_lost"},
                                                           {AgentStatus::waiting_for_parent, "waiting_for_leader"}};

}  // namespace formation
