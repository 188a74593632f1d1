#include "formation/control/agent_status.hpp"

namespace formation {

std::string to_string(AgentStatus status) { return enum_name<AgentStatus>(kAgentStatusNames, status); }

}  // namespace formation
