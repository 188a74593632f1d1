#include "formation/control/safety_filter.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include "formation/core/angles.hpp"

namespace formation {

namespace {

constexpr EnumName<bool> kOnOff[]{{true, "true"}, {false, "false"}};

// Slack on "keeps the constraint": the solver's own rounding, far below any distance that matters.
constexpr double kFeasibilityTolerance = 1e-9;

[[nodiscard]] bool finite2(const Eigen::Vector2d& u) noexcept { return std::isfinite(u.x()) && std::isfinite(u.y()); }

// The controlled point's velocity for a command, and back: p = axle + l·(cos θ, sin θ), ṗ = M(θ)·(v, ω).
[[nodiscard]] Eigen::Vector2d point_velocity(double heading, double v, double omega, double lookahead) noexcept {
  const double c = std::cos(heading);
  const double s = std::sin(heading);
  return {c * v - lookahead * s * omega, s * v + lookahead * c * omega};
}

[[nodiscard]] VelocityCommand command_of(double heading, const Eigen::Vector2d& u, double lookahead) noexcept {
  const double c = std::cos(heading);
  const double s = std::sin(heading);
  return {c * u.x() + s * u.y(), (-s * u.x() + c * u.y()) / lookahead};
}

[[nodiscard]] Eigen::Vector2d point_ahead(const Pose2& pose, double lookahead) noexcept {
  return {pose.x + lookahead * std::cos(pose.heading), pose.y + lookahead * std::sin(pose.heading)};
}

}  // namespace

const std::vector<Key<SafetyParams>>& SafetyParams::keys() {
  using P = SafetyParams;
  static const std::vector<Key<P>> keys{
      choice_key<P, bool>("enabled", "the safety filter on every robot (a command it need not change is unchanged)",
                          kOnOff, &P::enabled),
      real_key<P>("margin", "m", "kept beyond 2·robot.radius between robots", bounds(0.0, 100.0), &P::margin),
      real_key<P>("sensing_radius", "m", "a robot filters against the neighbours it hears within this",
                  positive(0.01, 1e4), &P::sensing_radius),
      real_key<P>("gain", "1/s",
                  "how fast the barrier may shrink (γ of dh/dt ≥ −γ·h); larger lets robots closer faster",
                  positive(1e-3, 1e3), &P::gain),
      real_key<P>("lookahead", "m", "the controlled point ahead of the wheel axle", positive(1e-3, 10.0),
                  &P::lookahead),
      real_key<P>("uncertainty_sigmas", "", "σ of each position estimate added to the footprints", bounds(0.0, 10.0),
                  &P::uncertainty_sigmas),
      real_key<P>("silent_time", "s", "how long a silent neighbour is kept, as a stopped obstacle", bounds(0.0, 3600.0),
                  &P::silent_time),
      real_key<P>("deadlock_time", "s", "held still far from the reference this long: a deadlock",
                  positive(0.01, 3600.0), &P::deadlock_time),
  };
  return keys;
}

void SafetyParams::validate(const std::string& prefix) const { validate_keys(*this, prefix, keys()); }

void keep_nearest(std::vector<HeardFrom>& heard, double sensing_radius) noexcept {
  std::erase_if(heard, [&](const HeardFrom& h) { return !(h.distance <= sensing_radius); });
  const auto by_id = [](const HeardFrom& a, const HeardFrom& b) { return a.id < b.id; };
  if (heard.size() > kMaxSafetyNeighbors) {
    std::nth_element(heard.begin(), heard.begin() + kMaxSafetyNeighbors, heard.end(),
                     [](const HeardFrom& a, const HeardFrom& b) {
                       return a.distance < b.distance || (a.distance == b.distance && a.id < b.id);
                     });
    heard.resize(kMaxSafetyNeighbors);
  }
  std::sort(heard.begin(), heard.end(), by_id);
}

NeighborState extrapolate_neighbor(const NeighborState& state, double t, double horizon) noexcept {
  NeighborState out = state;
  const double age = std::clamp(t - state.t, 0.0, horizon);
  if (age > 0.0) {
    const ArcStep step =
        unicycle_arc_step(Eigen::Vector3d(state.pose.x, state.pose.y, state.pose.heading), state.v, state.omega, age);
    out.pose = {step.pose.x(), step.pose.y(), step.pose.z()};
  }
  out.t = t;
  if (t - state.t > horizon) out.v = out.omega = 0.0;
  return out;
}

std::optional<Eigen::Vector2d> closest_feasible(const Eigen::Vector2d& target,
                                                std::span<const LinearConstraint> constraints) noexcept {
  if (!finite2(target)) return std::nullopt;
  Eigen::Vector2d u = target;
  for (std::size_t i = 0; i < constraints.size(); ++i) {
    const LinearConstraint& ci = constraints[i];
    if (!finite2(ci.a) || !std::isfinite(ci.b)) return std::nullopt;
    if (ci.a.dot(u) <= ci.b + kFeasibilityTolerance) continue;
    const double norm2 = ci.a.squaredNorm();
    if (norm2 == 0.0) return std::nullopt;  // 0 ≤ b broken: no u keeps it
    // The optimum moves onto line i: u(s) = base + s·dir, s limited by the constraints before i.
    const Eigen::Vector2d base = ci.a * (ci.b / norm2);
    const Eigen::Vector2d dir = Eigen::Vector2d(-ci.a.y(), ci.a.x()) / std::sqrt(norm2);
    double lo = -std::numeric_limits<double>::infinity();
    double hi = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < i; ++j) {
      const double along = constraints[j].a.dot(dir);
      const double room = constraints[j].b - constraints[j].a.dot(base);
      const double scale = constraints[j].a.norm();
      if (std::abs(along) <= 1e-12 * scale) {
        if (room < -kFeasibilityTolerance * std::max(1.0, scale)) return std::nullopt;  // parallel and apart
        continue;
      }
      if (along > 0.0) {
        hi = std::min(hi, room / along);
      } else {
        lo = std::max(lo, room / along);
      }
    }
    if (lo > hi) {
      if (lo - hi > kFeasibilityTolerance) return std::nullopt;
      hi = lo;
    }
    u = base + std::clamp(dir.dot(target - base), lo, hi) * dir;
  }
  return u;
}

void HoldClock::update(double t, bool filtered, double distance_to_reference, double deadlock_time) noexcept {
  if (distance_to_reference < kFar) {
    since.reset();
  } else if (!since) {
    if (filtered) {
      since = t;
      distance = distance_to_reference;
    }
  } else if (!deadlocked(t, deadlock_time) && distance_to_reference < kProgress * distance) {
    since = t;
    distance = distance_to_reference;
  }
}

VelocityCommand yield_right(const Pose2& pose, const ReferenceState& reference, double gain, double max_speed,
                            double lookahead) noexcept {
  const Eigen::Vector2d p = point_ahead(pose, lookahead);
  const Eigen::Vector2d goal = point_ahead({reference.x, reference.y, reference.heading}, lookahead);
  Eigen::Vector2d approach = gain * (goal - p);
  const double speed = approach.norm();
  if (speed > max_speed) approach *= max_speed / speed;
  const double c = std::cos(-std::numbers::pi / 4);
  const double s = std::sin(-std::numbers::pi / 4);
  const Eigen::Vector2d turned(c * approach.x() - s * approach.y(), s * approach.x() + c * approach.y());
  const Eigen::Vector2d u = turned + point_velocity(reference.heading, reference.v, reference.omega, lookahead);
  if (!finite2(u)) return {0.0, 0.0};
  return command_of(pose.heading, u, lookahead);
}

ControlledPoint controlled_point(const Pose2& pose, double v, double omega, double lookahead) noexcept {
  return {point_ahead(pose, lookahead), point_velocity(pose.heading, v, omega, lookahead)};
}

bool keeps_clear_of(const SafetySelf& self, const ControlledPoint& own, const NeighborState& heard,
                    const ControlledPoint& theirs, double t, double horizon, const SafetyParams& params,
                    const ClearanceSlack& slack) noexcept {
  // The relative slack on the bound: far above the filter's roundings (1e-16 of the coordinates and of the
  // constraint's terms), so that the filter, which computes the constraint in floating point, finds it kept.
  constexpr double kSlack = 1e-9;
  // As extrapolate_neighbor, at any time from t to t + duration: along its arc for its age (at most `age`), and
  // stopped beyond the horizon. On an arc the point moves at the constant speed |q̇| (no farther than that times
  // its age) and q̇ turns by ω·age (changing by at most that times |q̇|).
  const double end = t + std::max(0.0, slack.duration);
  const double age = std::clamp(end - heard.t, 0.0, horizon);
  const double speed = theirs.velocity.norm();
  const double own_speed = own.velocity.norm();
  const double reach =
      2.0 * self.radius + params.margin + 2.0 * params.lookahead +
      params.uncertainty_sigmas * (self.position_std + std::max(0.0, slack.position_std) + heard.position_std);
  const double inverse_gain = 1.0 / params.gain;
  const Eigen::Vector2d apart = own.position - theirs.position;
  const double distance = apart.norm();
  // How far p − q may be from `apart`: the neighbour's travel, the robot's slack and the coordinates' rounding.
  const double shift = speed * age + std::max(0.0, slack.position) +
                       kSlack * (1.0 + own.position.lpNorm<1>() + theirs.position.lpNorm<1>() + distance);
  // The constraint's slack over γ, |d|² − D² + 2dᵀw/γ, d = p − q within `shift` of `apart` and w = ṗ − q̇ within
  // `spread` of `relative`: 2dᵀw ≥ 2dᵀ·relative − 2|d|·spread and |d|² + 2dᵀ·relative/γ = |d + relative/γ|² −
  // |relative/γ|², so it is at least (|apart + relative/γ| − shift)₊² − |relative/γ|² − 2·spread·(|apart| +
  // shift)/γ − D² (docs/design.md, "Safety at run time"), which must exceed the filter's roundings of its terms.
  const auto keeps = [&](const Eigen::Vector2d& relative, double spread) {
    spread += std::max(0.0, slack.velocity) + kSlack * (1.0 + own_speed + speed);
    const double far = distance + shift;
    const Eigen::Vector2d ahead = relative * inverse_gain;
    const double towards = std::max(0.0, (apart + ahead).norm() - shift);
    const double worst = towards * towards - ahead.squaredNorm() - 2.0 * spread * far * inverse_gain - reach * reach;
    const double terms = far * far + reach * reach + 2.0 * far * (own_speed + speed + spread) * inverse_gain;
    return std::isfinite(worst) && std::isfinite(terms) && worst >= kSlack * (1.0 + terms);
  };
  // Still on its arc at some time of the window; stopped (q̇ = 0) at some time of it. Neither: a time not a number.
  const bool moving = t - heard.t <= horizon;
  const bool stopped = end - heard.t > horizon;
  if (!std::isfinite(own_speed) || !(moving || stopped)) return false;
  return (!moving || keeps(own.velocity - theirs.velocity, std::abs(heard.omega) * age * speed)) &&
         (!stopped || keeps(own.velocity, 0.0));
}

void obstacle_constraints(const ObstacleField& field, const SafetySelf& self, const SafetyParams& params,
                          std::vector<std::size_t>& scratch, std::vector<LinearConstraint>& out) {
  out.clear();
  const Eigen::Vector2d p = point_ahead(self.pose, params.lookahead);
  if (!finite2(p)) return;
  const double reach = self.radius + params.margin + params.lookahead + params.uncertainty_sigmas * self.position_std;
  const auto barrier = [&](std::size_t index, double d) {
    // The signed distance's gradient by central differences: it holds for circles, polygons and walls alike.
    constexpr double kStep = 1e-4;
    const Eigen::Vector2d grad((field.distance_to(index, p + Eigen::Vector2d(kStep, 0.0)) -
                                field.distance_to(index, p - Eigen::Vector2d(kStep, 0.0))) /
                                   (2.0 * kStep),
                               (field.distance_to(index, p + Eigen::Vector2d(0.0, kStep)) -
                                field.distance_to(index, p - Eigen::Vector2d(0.0, kStep))) /
                                   (2.0 * kStep));
    if (finite2(grad) && std::isfinite(d)) out.push_back({-grad, params.gain * (d - reach)});
  };
  field.within(p, params.sensing_radius, scratch);
  if (scratch.size() > kMaxSafetyObstacles) {
    std::partial_sort(scratch.begin(), scratch.begin() + kMaxSafetyObstacles, scratch.end(),
                      [&](std::size_t a, std::size_t b) { return field.distance_to(a, p) < field.distance_to(b, p); });
    scratch.resize(kMaxSafetyObstacles);
  }
  for (const std::size_t index : scratch) barrier(index, field.distance_to(index, p));
  if (field.arena()) {
    const double d = field.distance_to(ObstacleDistance::kArena, p);
    if (d <= params.sensing_radius) barrier(ObstacleDistance::kArena, d);
  }
}

SafetyOutcome safety_filter(const SafetySelf& self, const VelocityCommand& nominal,
                            std::span<const NeighborState> neighbors, const SafetyParams& params,
                            std::span<const LinearConstraint> statics) noexcept {
  SafetyOutcome outcome{nominal, SafetyAction::none};
  if (!params.enabled || (neighbors.empty() && statics.empty())) return outcome;
  const double l = params.lookahead;
  const Eigen::Vector2d p = point_ahead(self.pose, l);
  const Eigen::Vector2d target = point_velocity(self.pose.heading, nominal.v, nominal.omega, l);
  if (!finite2(p) || !finite2(target)) return {{0.0, 0.0}, SafetyAction::blocked};

  std::array<LinearConstraint, kMaxSafetyNeighbors + kMaxSafetyObstacles + 1 + 4> constraints;
  std::size_t count = 0;
  bool violated = false;
  for (const NeighborState& n : neighbors) {
    if (count == kMaxSafetyNeighbors) break;
    const Eigen::Vector2d q = point_ahead(n.pose, l);
    const Eigen::Vector2d q_dot = point_velocity(n.pose.heading, n.v, n.omega, l);
    if (!finite2(q) || !finite2(q_dot)) continue;
    const double reach =
        2.0 * self.radius + params.margin + 2.0 * l + params.uncertainty_sigmas * (self.position_std + n.position_std);
    const Eigen::Vector2d d = p - q;
    const double h = d.squaredNorm() - reach * reach;
    // dh/dt = 2·dᵀ(ṗ − q̇) ≥ −γ·h, as a·ṗ ≤ b.
    LinearConstraint c{-2.0 * d, params.gain * h - 2.0 * d.dot(q_dot)};
    violated = violated || c.a.dot(target) > c.b;
    constraints[count++] = c;
  }
  for (const LinearConstraint& c : statics.first(std::min(statics.size(), kMaxSafetyObstacles + 1))) {
    violated = violated || c.a.dot(target) > c.b;
    constraints[count++] = c;
  }
  if (!violated) return outcome;
  // What the wheels can do, |v ± ω·b/2| ≤ max_wheel_speed, as constraints on ṗ (v and ω are linear in it),
  // so that the wheel limit applied afterwards never bends a safe command into an unsafe one.
  const double c = std::cos(self.pose.heading);
  const double s = std::sin(self.pose.heading);
  const Eigen::Vector2d v_row(c, s);
  const Eigen::Vector2d omega_row = Eigen::Vector2d(-s, c) * (0.5 * self.wheel_base / l);
  for (const double side : {1.0, -1.0}) {
    constraints[count++] = {v_row + side * omega_row, self.max_wheel_speed};
    constraints[count++] = {-(v_row + side * omega_row), self.max_wheel_speed};
  }
  const std::optional<Eigen::Vector2d> safe =
      closest_feasible(target, std::span<const LinearConstraint>(constraints.data(), count));
  if (!safe) return {{0.0, 0.0}, SafetyAction::blocked};
  const VelocityCommand command = command_of(self.pose.heading, *safe, l);
  if (!std::isfinite(command.v) || !std::isfinite(command.omega)) return {{0.0, 0.0}, SafetyAction::blocked};
  return {command, SafetyAction::adjusted};
}

}  // namespace formation
