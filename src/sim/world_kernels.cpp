// The World's data-parallel kernels (docs/design.md, "The data-parallel core"). Highway compiles this file
// once per instruction set (foreach_target) and dispatches at run time. Every lane is computed with IEEE
// products, sums, quotients and square roots only, and this file is compiled with -ffp-contract=off, so
// that no target fuses a*b + c: the bits are the same on every target and for any number of lanes.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "world_kernels.cpp"
#include <hwy/foreach_target.h>  // must come before highway.h
#include <hwy/highway.h>

#include <Random123/philox.h>

#include <algorithm>
#include <numbers>

#include "core/arc_step-inl.h"
#include "core/lanes-inl.h"
#include "formation/sim/world_kernels.hpp"

HWY_BEFORE_NAMESPACE();
namespace formation::kernels {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;
using simd::HWY_NAMESPACE::ArcChord;
using simd::HWY_NAMESPACE::ArcChordLanes;
using simd::HWY_NAMESPACE::ForLanes;
using simd::HWY_NAMESPACE::SinCos;
using simd::HWY_NAMESPACE::V;
using simd::HWY_NAMESPACE::WrapAngle;

// ln x for finite x > 0 (fdlibm's __ieee754_log): x = 2^e·m with m in [√2/2, √2), ln(1 + f) from
// s = f/(2 + f). Normal numbers only: the Box–Muller uniforms are ≥ 2⁻⁵³.
template <class D>
HWY_INLINE V<D> Log(D d, V<D> x) {
  const hn::RebindToUnsigned<D> du;
  const auto bits = hn::BitCast(du, x);
  // The exponent field as a double: OR into the mantissa of 2⁵², subtract 2⁵².
  const V<D> field =
      hn::Sub(hn::BitCast(d, hn::Or(hn::ShiftRight<52>(bits), hn::Set(du, 0x4330000000000000ULL))), hn::Set(d, 0x1p52));
  V<D> m =
      hn::BitCast(d, hn::Or(hn::And(bits, hn::Set(du, 0x000FFFFFFFFFFFFFULL)), hn::Set(du, 0x3FF0000000000000ULL)));
  const auto big = hn::Gt(m, hn::Set(d, std::numbers::sqrt2));
  m = hn::IfThenElse(big, hn::Mul(m, hn::Set(d, 0.5)), m);
  const V<D> e = hn::Add(hn::Sub(field, hn::Set(d, 1023.0)), hn::IfThenElseZero(big, hn::Set(d, 1.0)));
  const V<D> f = hn::Sub(m, hn::Set(d, 1.0));
  const V<D> s = hn::Div(f, hn::Add(hn::Set(d, 2.0), f));
  const V<D> z = hn::Mul(s, s);
  const V<D> w = hn::Mul(z, z);
  const V<D> t1 = hn::Mul(w, hn::Add(hn::Set(d, 3.999999999940941908e-01),
                                     hn::Mul(w, hn::Add(hn::Set(d, 2.222219843214978396e-01),
                                                        hn::Mul(w, hn::Set(d, 1.531383769920937332e-01))))));
  const V<D> t2 =
      hn::Mul(z, hn::Add(hn::Set(d, 6.666666666666735130e-01),
                         hn::Mul(w, hn::Add(hn::Set(d, 2.857142874366239149e-01),
                                            hn::Mul(w, hn::Add(hn::Set(d, 1.818357216161805012e-01),
                                                               hn::Mul(w, hn::Set(d, 1.479819860511658591e-01))))))));
  const V<D> big_r = hn::Add(t2, t1);
  const V<D> hfsq = hn::Mul(hn::Mul(hn::Set(d, 0.5), f), f);
  const V<D> low = hn::Add(hn::Mul(s, hn::Add(hfsq, big_r)), hn::Mul(e, hn::Set(d, 1.90821492927058770002e-10)));
  return hn::Sub(hn::Mul(e, hn::Set(d, 6.93147180369123816490e-01)), hn::Sub(hn::Sub(hfsq, low), f));
}

template <class D>
HWY_INLINE V<D> Clamp(V<D> v, V<D> low, V<D> high) {
  return hn::Min(hn::Max(v, low), high);
}

// One wheel's PID memory, loaded from and stored to the arrays.
template <class D>
struct Pid {
  V<D> integral, previous, derivative, primed;
};

// wheel_driver_step for one wheel: the feedforward from the nominal motor (its rate term included),
// clamped to the rail, then pid_step (or the feedforward alone). A lane with a non-finite input gets 0 V
// and keeps its PID memory, as pid_step's `valid` false.
template <class D>
HWY_INLINE V<D> DriveWheel(D d, const DriveConstants& k, V<D> target, V<D> held, V<D> speed, Pid<D>& pid) {
  const MotorParams& motor = k.nominal;
  const V<D> radius = hn::Set(d, motor.wheel_radius);
  const V<D> limit = hn::Set(d, motor.max_voltage);
  const V<D> rate = hn::Div(target, radius);
  const V<D> rate_derivative = hn::Div(hn::Div(hn::Sub(target, held), hn::Set(d, k.dt)), radius);
  const V<D> torque = hn::Add(hn::Mul(hn::Set(d, motor.viscous_friction), rate),
                              hn::Mul(hn::Set(d, motor.rotor_inertia + k.inertia_share), rate_derivative));
  const V<D> raw = hn::Add(hn::Div(hn::Mul(hn::Set(d, motor.resistance), torque), hn::Set(d, motor.torque_constant)),
                           hn::Mul(hn::Set(d, motor.backemf_constant), rate));
  const auto valid = hn::And(hn::And(hn::IsFinite(target), hn::IsFinite(speed)), hn::Not(hn::IsNaN(raw)));
  const V<D> feedforward = Clamp(raw, hn::Neg(limit), limit);
  if (!k.pid) return hn::IfThenElseZero(valid, feedforward);

  const WheelPidGains& g = k.gains;
  const V<D> dt = hn::Set(d, k.dt);
  const V<D> tf = hn::Set(d, g.derivative_filter_time);
  const V<D> error = hn::Sub(target, speed);
  const V<D> derivative =
      hn::IfThenElseZero(hn::Ne(pid.primed, hn::Zero(d)),
                         hn::Div(hn::Add(hn::Mul(tf, pid.derivative), hn::Sub(speed, pid.previous)), hn::Add(tf, dt)));
  const V<D> integral = hn::Add(pid.integral, hn::Mul(hn::Mul(hn::Set(d, g.ki), error), dt));
  const V<D> proportional = hn::Mul(hn::Set(d, g.kp), hn::Sub(hn::Mul(hn::Set(d, g.setpoint_weight), target), speed));
  const V<D> unsaturated =
      hn::Sub(hn::Add(hn::Add(feedforward, proportional), integral), hn::Mul(hn::Set(d, g.kd), derivative));
  const V<D> out = Clamp(unsaturated, hn::Neg(limit), limit);
  const double tracking = std::min(g.antiwindup_gain * k.dt, 1.0);
  const V<D> unwound = hn::Add(integral, hn::Mul(hn::Set(d, tracking), hn::Sub(out, unsaturated)));
  pid.integral = hn::IfThenElse(valid, unwound, pid.integral);
  pid.derivative = hn::IfThenElse(valid, derivative, pid.derivative);
  pid.previous = hn::IfThenElse(valid, speed, pid.previous);
  pid.primed = hn::IfThenElse(valid, hn::Set(d, 1.0), pid.primed);
  return hn::IfThenElseZero(valid, out);
}

// DifferentialDrive's clamp_voltage: a non-finite voltage is the driver off.
template <class D>
HWY_INLINE V<D> RailVoltage(D d, V<D> voltage, double rail) {
  return hn::IfThenElseZero(hn::IsFinite(voltage), Clamp(voltage, hn::Set(d, -rail), hn::Set(d, rail)));
}

template <class D>
HWY_INLINE void AdvanceLanes(D d, const DriveConstants& k, RobotArrays& r, std::size_t i) {
  const V<D> half = hn::Set(d, 0.5);
  const V<D> dt = hn::Set(d, k.dt);
  const V<D> base = hn::Set(d, k.wheel_base);
  const V<D> radius_left = hn::Set(d, k.radius_left);
  const V<D> radius_right = hn::Set(d, k.radius_right);

  // wheel_speeds(v, ω, l): v ∓ ω·l/2.
  const V<D> command_v = hn::LoadU(d, &r.command_v[i]);
  const V<D> turn = hn::Mul(hn::Mul(half, hn::LoadU(d, &r.command_omega[i])), base);
  const V<D> target_left = hn::Sub(command_v, turn);
  const V<D> target_right = hn::Add(command_v, turn);

  V<D> x[4] = {hn::LoadU(d, &r.current_left[i]), hn::LoadU(d, &r.current_right[i]), hn::LoadU(d, &r.rate_left[i]),
               hn::LoadU(d, &r.rate_right[i])};
  const V<D> speed_left = hn::Mul(radius_left, x[2]);
  const V<D> speed_right = hn::Mul(radius_right, x[3]);

  Pid<D> left{hn::LoadU(d, &r.integral_left[i]), hn::LoadU(d, &r.previous_left[i]), hn::LoadU(d, &r.derivative_left[i]),
              hn::LoadU(d, &r.primed_left[i])};
  Pid<D> right{hn::LoadU(d, &r.integral_right[i]), hn::LoadU(d, &r.previous_right[i]),
               hn::LoadU(d, &r.derivative_right[i]), hn::LoadU(d, &r.primed_right[i])};
  const V<D> u[2] = {
      RailVoltage(d, DriveWheel(d, k, target_left, hn::LoadU(d, &r.held_left[i]), speed_left, left), k.rail_left),
      RailVoltage(d, DriveWheel(d, k, target_right, hn::LoadU(d, &r.held_right[i]), speed_right, right), k.rail_right)};
  hn::StoreU(left.integral, d, &r.integral_left[i]);
  hn::StoreU(left.previous, d, &r.previous_left[i]);
  hn::StoreU(left.derivative, d, &r.derivative_left[i]);
  hn::StoreU(left.primed, d, &r.primed_left[i]);
  hn::StoreU(right.integral, d, &r.integral_right[i]);
  hn::StoreU(right.previous, d, &r.previous_right[i]);
  hn::StoreU(right.derivative, d, &r.derivative_right[i]);
  hn::StoreU(right.primed, d, &r.primed_right[i]);
  hn::StoreU(target_left, d, &r.held_left[i]);
  hn::StoreU(target_right, d, &r.held_right[i]);

  const V<D> v0 = hn::Mul(half, hn::Add(speed_left, speed_right));
  const V<D> omega0 = hn::Div(hn::Sub(speed_right, speed_left), base);

  // x⁺ = Φ·x + Γ·u, summed column by column (the order of Eigen's fixed-size product).
  V<D> next[4];
  for (int row = 0; row < 4; ++row) {
    V<D> sum = hn::Mul(hn::Set(d, k.phi[row][0]), x[0]);
    for (int col = 1; col < 4; ++col) sum = hn::Add(sum, hn::Mul(hn::Set(d, k.phi[row][col]), x[col]));
    const V<D> input = hn::Add(hn::Mul(hn::Set(d, k.gamma[row][0]), u[0]), hn::Mul(hn::Set(d, k.gamma[row][1]), u[1]));
    next[row] = hn::Add(sum, input);
  }
  hn::StoreU(next[0], d, &r.current_left[i]);
  hn::StoreU(next[1], d, &r.current_right[i]);
  hn::StoreU(next[2], d, &r.rate_left[i]);
  hn::StoreU(next[3], d, &r.rate_right[i]);

  const V<D> wheels_left = hn::Mul(radius_left, next[2]);
  const V<D> wheels_right = hn::Mul(radius_right, next[3]);
  const V<D> v = hn::Mul(half, hn::Add(wheels_left, wheels_right));
  const V<D> omega = hn::Div(hn::Sub(wheels_right, wheels_left), base);
  hn::StoreU(wheels_left, d, &r.wheels_left[i]);
  hn::StoreU(wheels_right, d, &r.wheels_right[i]);
  hn::StoreU(v, d, &r.v[i]);
  hn::StoreU(omega, d, &r.omega[i]);

  // The speeds change smoothly within a step (the motors' lag); their mean moves the body along an arc:
  // unicycle_arc_step's chord (src/core/arc_step-inl.h).
  const V<D> mean_v = hn::Mul(half, hn::Add(v0, v));
  const V<D> mean_omega = hn::Mul(half, hn::Add(omega0, omega));
  const V<D> heading = hn::LoadU(d, &r.heading[i]);
  const ArcChord<D> arc = ArcChordLanes(d, heading, mean_v, mean_omega, dt);
  hn::StoreU(hn::Add(hn::LoadU(d, &r.x[i]), arc.dx), d, &r.x[i]);
  hn::StoreU(hn::Add(hn::LoadU(d, &r.y[i]), arc.dy), d, &r.y[i]);
  hn::StoreU(WrapAngle(d, hn::Add(heading, hn::Mul(mean_omega, dt))), d, &r.heading[i]);
}

void AdvanceRobots(const DriveConstants& k, RobotArrays& robots, std::size_t begin, std::size_t end) {
  ForLanes(begin, end, [&](auto d, std::size_t i) { AdvanceLanes(d, k, robots, i); });
}

// Philox4x64-10 words as Box–Muller's two uniforms: u₁ in (0, 1] (its logarithm is finite), u₂ in [0, 1).
void Uniforms(std::uint64_t seed, NoiseStream stream, std::uint64_t step, std::uint64_t word, std::uint64_t robot,
              double& u1, double& u2) {
  using Philox = r123::Philox4x64;
  const Philox::ctr_type counter{{robot, step, static_cast<std::uint64_t>(stream), word}};
  const Philox::key_type key{{seed, 0}};
  const Philox::ctr_type block = Philox()(counter, key);
  u1 = static_cast<double>((block[0] >> 11) + 1) * 0x1p-53;
  u2 = static_cast<double>(block[1] >> 11) * 0x1p-53;
}

void NormalPairs(std::uint64_t seed, NoiseStream stream, std::uint64_t step, std::uint64_t word,
                 std::uint64_t first_robot, double* first, double* second, std::size_t count) {
  // The uniforms are drawn into the output arrays, then transformed in place.
  for (std::size_t i = 0; i < count; ++i) Uniforms(seed, stream, step, word, first_robot + i, first[i], second[i]);
  ForLanes(0, count, [&](auto d, std::size_t i) {
    const auto radius = hn::Sqrt(hn::Mul(hn::Set(d, -2.0), Log(d, hn::LoadU(d, first + i))));
    decltype(hn::Zero(d)) sin, cos;
    SinCos(d, hn::Mul(hn::Set(d, 2.0 * std::numbers::pi), hn::LoadU(d, second + i)), sin, cos);
    hn::StoreU(hn::Mul(radius, cos), d, first + i);
    hn::StoreU(hn::Mul(radius, sin), d, second + i);
  });
}

void UniformTriples(std::uint64_t seed, NoiseStream stream, std::uint64_t step, std::uint64_t word,
                    std::uint64_t first_robot, double* a, double* b, double* c, std::size_t count) {
  using Philox = r123::Philox4x64;
  const Philox::key_type key{{seed, 0}};
  for (std::size_t i = 0; i < count; ++i) {
    const Philox::ctr_type block = Philox()({{first_robot + i, step, static_cast<std::uint64_t>(stream), word}}, key);
    a[i] = static_cast<double>(block[0] >> 11) * 0x1p-53;
    b[i] = static_cast<double>(block[1] >> 11) * 0x1p-53;
    c[i] = static_cast<double>(block[2] >> 11) * 0x1p-53;
  }
}

void AnchorDistances(const double* x, const double* y, double z, double ax, double ay, double az, double* out,
                     std::size_t count) {
  ForLanes(0, count, [&](auto d, std::size_t i) {
    const auto dx = hn::Sub(hn::LoadU(d, x + i), hn::Set(d, ax));
    const auto dy = hn::Sub(hn::LoadU(d, y + i), hn::Set(d, ay));
    const auto dz = hn::Set(d, z - az);
    hn::StoreU(hn::Sqrt(hn::Add(hn::Add(hn::Mul(dx, dx), hn::Mul(dy, dy)), hn::Mul(dz, dz))), d, out + i);
  });
}

void SinCosArrays(const double* x, double* sin, double* cos, std::size_t count) {
  ForLanes(0, count, [&](auto d, std::size_t i) {
    decltype(hn::Zero(d)) s, c;
    SinCos(d, hn::LoadU(d, x + i), s, c);
    hn::StoreU(s, d, sin + i);
    hn::StoreU(c, d, cos + i);
  });
}

void LogArray(const double* x, double* out, std::size_t count) {
  ForLanes(0, count, [&](auto d, std::size_t i) { hn::StoreU(Log(d, hn::LoadU(d, x + i)), d, out + i); });
}

const char* TargetName() { return hwy::TargetName(HWY_TARGET); }

}  // namespace HWY_NAMESPACE
}  // namespace formation::kernels
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <stdexcept>

namespace formation::kernels {

HWY_EXPORT(AdvanceRobots);
HWY_EXPORT(NormalPairs);
HWY_EXPORT(UniformTriples);
HWY_EXPORT(AnchorDistances);
HWY_EXPORT(SinCosArrays);
HWY_EXPORT(LogArray);
HWY_EXPORT(TargetName);

DriveConstants::DriveConstants(const DifferentialDrive& drive, const WheelDriverParams& driver)
    : radius_left(drive.params().left.wheel_radius),
      radius_right(drive.params().right.wheel_radius),
      rail_left(drive.params().left.max_voltage),
      rail_right(drive.params().right.max_voltage),
      wheel_base(drive.params().wheel_base),
      nominal(driver.nominal),
      inertia_share(body_inertia_share(driver.body_mass, driver.nominal.wheel_radius)),
      gains(driver.gains),
      pid(driver.mode == WheelControlMode::pid),
      dt(drive.dt()) {
  for (int row = 0; row < 4; ++row) {
    for (int col = 0; col < 4; ++col) phi[row][col] = drive.phi()(row, col);
    for (int col = 0; col < 2; ++col) gamma[row][col] = drive.gamma()(row, col);
  }
}

void RobotArrays::resize(std::size_t robots) {
  for (std::vector<double>* array : {&x,
                                     &y,
                                     &heading,
                                     &current_left,
                                     &current_right,
                                     &rate_left,
                                     &rate_right,
                                     &integral_left,
                                     &integral_right,
                                     &previous_left,
                                     &previous_right,
                                     &derivative_left,
                                     &derivative_right,
                                     &primed_left,
                                     &primed_right,
                                     &held_left,
                                     &held_right,
                                     &command_v,
                                     &command_omega,
                                     &wheels_left,
                                     &wheels_right,
                                     &v,
                                     &omega}) {
    array->resize(robots, 0.0);
  }
}

void advance_robots(const DriveConstants& constants, RobotArrays& robots, std::size_t begin, std::size_t end) {
  HWY_DYNAMIC_DISPATCH(AdvanceRobots)(constants, robots, begin, std::min(end, robots.size()));
}

void normal_pairs(std::uint64_t seed, NoiseStream stream, std::uint64_t step, std::uint64_t word,
                  std::uint64_t first_robot, std::span<double> first, std::span<double> second) {
  if (first.size() != second.size()) throw std::invalid_argument("normal_pairs: two arrays of the same size");
  HWY_DYNAMIC_DISPATCH(NormalPairs)(seed, stream, step, word, first_robot, first.data(), second.data(), first.size());
}

void uniforms(std::uint64_t seed, NoiseStream stream, std::uint64_t step, std::uint64_t word, std::uint64_t first_robot,
              std::span<double> a, std::span<double> b, std::span<double> c) {
  if (b.size() != a.size() || c.size() != a.size()) throw std::invalid_argument("uniforms: arrays of one size");
  HWY_DYNAMIC_DISPATCH(UniformTriples)(seed, stream, step, word, first_robot, a.data(), b.data(), c.data(), a.size());
}

void anchor_distances(std::span<const double> x, std::span<const double> y, double z, const Eigen::Vector3d& anchor,
                      std::span<double> out) {
  if (y.size() != x.size() || out.size() != x.size())
    throw std::invalid_argument("anchor_distances: arrays of one size");
  HWY_DYNAMIC_DISPATCH(AnchorDistances)
  (x.data(), y.data(), z, anchor.x(), anchor.y(), anchor.z(), out.data(), x.size());
}

void encoder_speeds(const RobotArrays& robots, std::uint64_t seed, double sigma, std::uint64_t step, std::size_t begin,
                    std::size_t end, std::span<WheelSpeeds> out) {
  end = std::min({end, robots.size(), begin + out.size()});
  if (sigma <= 0.0) {
    for (std::size_t robot = begin; robot < end; ++robot)
      out[robot - begin] = {robots.wheels_left[robot], robots.wheels_right[robot]};
    return;
  }
  // Blocks of robots on the stack: their normals, then the speeds.
  constexpr std::size_t kBlock = 64;
  double left[kBlock];
  double right[kBlock];
  for (std::size_t first = begin; first < end; first += kBlock) {
    const std::size_t count = std::min(kBlock, end - first);
    HWY_DYNAMIC_DISPATCH(NormalPairs)(seed, NoiseStream::encoders, step, 0, first, left, right, count);
    for (std::size_t j = 0; j < count; ++j) {
      const std::size_t robot = first + j;
      out[robot - begin] = {robots.wheels_left[robot] + sigma * left[j], robots.wheels_right[robot] + sigma * right[j]};
    }
  }
}

void sin_cos(std::span<const double> x, std::span<double> sin, std::span<double> cos) {
  if (sin.size() != x.size() || cos.size() != x.size()) throw std::invalid_argument("sin_cos: arrays of one size");
  HWY_DYNAMIC_DISPATCH(SinCosArrays)(x.data(), sin.data(), cos.data(), x.size());
}

void natural_log(std::span<const double> x, std::span<double> out) {
  if (out.size() != x.size()) throw std::invalid_argument("natural_log: arrays of one size");
  HWY_DYNAMIC_DISPATCH(LogArray)(x.data(), out.data(), x.size());
}

std::string chosen_target() { return HWY_DYNAMIC_DISPATCH(TargetName)(); }

}  // namespace formation::kernels
#endif  // HWY_ONCE
