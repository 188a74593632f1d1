#include "formation/control/agent_params.hpp"

#include "formation/core/validation.hpp"

namespace formation {

std::string to_string(ControlMode mode) { return enum_name<ControlMode>(kControlModeNames, mode); }

// The key keeps its name, control.leader_timeout, for the scenario files (docs/design.md, "Names kept").
void ControlParams::validate(const std::string& prefix) const {
  gains.validate(prefix);
  require_positive(join_key(prefix, "leader_timeout"), parent_timeout);
  require_positive(join_key(prefix, "max_decel"), max_decel);
  require_non_negative(join_key(prefix, "open_loop_min_chord"), open_loop_min_chord);
  // The ranges of the scenario file's key table (src/io/scenario_file.cpp).
  require_in_range(join_key(prefix, "leader_timeout"), parent_timeout, 1e-5, 1e6);
  require_in_range(join_key(prefix, "max_decel"), max_decel, 1e-3, 1000.0);
  require_in_range(join_key(prefix, "open_loop_min_chord"), open_loop_min_chord, 0.0, 1e4);
}

void AgentParams::validate() const {
  control.validate();
  require_positive("wheel_base", wheel_base);
  require_positive("max_wheel_speed", max_wheel_speed);
  require_positive("dt", dt);
  uwb.validate();
  ekf.validate();
}

}  // namespace formation
