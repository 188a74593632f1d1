#include "formation/control/agent_params.hpp"

#include <algorithm>
#include <cmath>

#include "formation/core/validation.hpp"
#include "formation/localization/localizer.hpp"

namespace formation {

std::string to_string(ControlMode mode) { return enum_name<ControlMode>(kControlModeNames, mode); }

const std::vector<Key<ControlParams>>& ControlParams::keys() {
  using P = ControlParams;
  static const std::vector<Key<P>> keys = [] {
    std::vector<Key<P>> k{choice_key<P, ControlMode>(
        "mode", "closed_loop: feedback on the estimated pose; open_loop: the paper's", kControlModeNames, &P::mode)};
    k.push_back(choice_key<P, TrackingLaw>(
        "law", "closed_loop's tracking law: Kanayama's, pure pursuit, or Nav2's regulated pure pursuit",
        kTrackingLawNames, &P::law));
    append_keys(k, "", TrackingGains::keys(), &P::gains);
    k.push_back(real_key<P>("leader_timeout", "s", "without a leader state for this long, a follower brakes to a stop",
                            positive(1e-5, 1e6), &P::parent_timeout));
    k.push_back(optional_key<P>(
        "broadcast_rate", "Hz",
        "how often a robot sends its state to those that follow it (null: every control step, 1/sim.dt; in open_loop "
        "mode uwb.rate, with its fixes)",
        positive(1e-3, 1e5, "1/sim.dt over a whole number"), &P::broadcast_rate));
    k.push_back(real_key<P>("max_decel", "m/s^2", "braking when the leader is lost", kAccel, &P::max_decel));
    k.push_back(real_key<P>("open_loop_min_chord", "m",
                            "open_loop: differentiate desired positions over chords at least this long",
                            bounds(0.0, 1e4), &P::open_loop_min_chord));
    append_keys(k, "pursuit", PursuitParams::keys(), &P::pursuit);
    return k;
  }();
  return keys;
}

void ControlParams::validate(const std::string& prefix) const {
  validate_keys(*this, prefix, keys());
  pursuit.validate(join_key(prefix, "pursuit"));
}

void AgentParams::validate() const {
  control.validate();
  require_positive("wheel_base", wheel_base);
  require_positive("max_wheel_speed", max_wheel_speed);
  require_positive("dt", dt);
  uwb.validate();
  ekf.validate();
  safety.validate();
  require_positive("radius", radius);
  validate_localization(uwb, ekf);
}

std::size_t broadcast_period(std::optional<double> rate, ControlMode mode, double uwb_rate, double dt) noexcept {
  if (!rate && mode == ControlMode::closed_loop) return 1;
  const double steps = std::round(1.0 / (rate.value_or(uwb_rate) * dt));
  return steps >= 1.0 ? static_cast<std::size_t>(steps) : 1;
}

double AgentParams::broadcast_interval() const noexcept {
  return static_cast<double>(broadcast_period(control.broadcast_rate, control.mode, uwb.rate, dt)) * dt;
}

double AgentParams::parent_horizon() const noexcept { return 1.5 * std::max(broadcast_interval(), 1.0 / uwb.rate); }

}  // namespace formation
