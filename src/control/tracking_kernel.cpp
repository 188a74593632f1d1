// The tracking law as a data-parallel kernel (docs/design.md, "The data-parallel core"): Highway compiles this
// file once per instruction set and dispatches at run time; its lanes use the World's sine, cosine and wrap
// (src/core/lanes-inl.h) and IEEE products and sums only (-ffp-contract=off), so that the bits are the same on
// every target, for any number of lanes and any split of the robots. tracking_error and kanayama_control are
// these kernels on one robot.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "tracking_kernel.cpp"
#include <hwy/foreach_target.h>  // must come before highway.h
#include <hwy/highway.h>

#include <algorithm>
#include <cstddef>

#include "core/lanes-inl.h"
#include "formation/control/tracking.hpp"

HWY_BEFORE_NAMESPACE();
namespace formation {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;
using simd::HWY_NAMESPACE::ForLanes;
using simd::HWY_NAMESPACE::SinCos;
using simd::HWY_NAMESPACE::V;
using simd::HWY_NAMESPACE::WrapAngle;

// Robots gathered from the callers' structures into arrays of this many, on the stack.
constexpr std::size_t kBlock = 64;

struct Block {
  double rx[kBlock], ry[kBlock], rh[kBlock], rv[kBlock], rw[kBlock];  // reference pose, v, ω
  double ex[kBlock], ey[kBlock], eh[kBlock];                          // estimated pose
  double along[kBlock], cross[kBlock], heading[kBlock];               // outputs
};

void Gather(Block& b, const ReferenceState* references, const Pose2* estimates, std::size_t count) {
  for (std::size_t i = 0; i < count; ++i) {
    b.rx[i] = references[i].x;
    b.ry[i] = references[i].y;
    b.rh[i] = references[i].heading;
    b.rv[i] = references[i].v;
    b.rw[i] = references[i].omega;
    b.ex[i] = estimates[i].x;
    b.ey[i] = estimates[i].y;
    b.eh[i] = estimates[i].heading;
  }
}

// R(θ)ᵀ·(p_r − p) with (cos θ, sin θ) of the estimate's heading, and e_θ = wrap(θ_r − θ).
template <class D>
HWY_INLINE void ErrorLanes(D d, const Block& b, std::size_t i, V<D>& along, V<D>& cross, V<D>& heading) {
  const V<D> dx = hn::Sub(hn::LoadU(d, b.rx + i), hn::LoadU(d, b.ex + i));
  const V<D> dy = hn::Sub(hn::LoadU(d, b.ry + i), hn::LoadU(d, b.ey + i));
  const V<D> theta = hn::LoadU(d, b.eh + i);
  V<D> s, c;
  SinCos(d, theta, s, c);
  along = hn::Add(hn::Mul(c, dx), hn::Mul(s, dy));
  cross = hn::Add(hn::Mul(hn::Neg(s), dx), hn::Mul(c, dy));
  heading = WrapAngle(d, hn::Sub(hn::LoadU(d, b.rh + i), theta));
}

void TrackingErrors(const ReferenceState* references, const Pose2* estimates, TrackingError* out, std::size_t count) {
  Block b;
  for (std::size_t first = 0; first < count; first += kBlock) {
    const std::size_t n = std::min(kBlock, count - first);
    Gather(b, references + first, estimates + first, n);
    ForLanes(0, n, [&](auto d, std::size_t i) {
      V<decltype(d)> along, cross, heading;
      ErrorLanes(d, b, i, along, cross, heading);
      hn::StoreU(along, d, b.along + i);
      hn::StoreU(cross, d, b.cross + i);
      hn::StoreU(heading, d, b.heading + i);
    });
    for (std::size_t i = 0; i < n; ++i) out[first + i] = {b.along[i], b.cross[i], b.heading[i]};
  }
}

// v = v_r·cos e_θ + k_x·e_x, ω = ω_r + v_r·(k_y·e_y + k_θ·sin e_θ); along and cross hold the outputs.
void KanayamaControls(const ReferenceState* references, const Pose2* estimates, const TrackingGains& gains,
                      VelocityCommand* out, std::size_t count) {
  Block b;
  for (std::size_t first = 0; first < count; first += kBlock) {
    const std::size_t n = std::min(kBlock, count - first);
    Gather(b, references + first, estimates + first, n);
    ForLanes(0, n, [&](auto d, std::size_t i) {
      V<decltype(d)> along, cross, heading, s, c;
      ErrorLanes(d, b, i, along, cross, heading);
      SinCos(d, heading, s, c);
      const auto v_r = hn::LoadU(d, b.rv + i);
      const auto v = hn::Add(hn::Mul(v_r, c), hn::Mul(hn::Set(d, gains.k_x), along));
      const auto turn = hn::Add(hn::Mul(hn::Set(d, gains.k_y), cross), hn::Mul(hn::Set(d, gains.k_theta), s));
      hn::StoreU(v, d, b.along + i);
      hn::StoreU(hn::Add(hn::LoadU(d, b.rw + i), hn::Mul(v_r, turn)), d, b.cross + i);
    });
    for (std::size_t i = 0; i < n; ++i) out[first + i] = {b.along[i], b.cross[i]};
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace formation
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <stdexcept>

namespace formation {

HWY_EXPORT(TrackingErrors);
HWY_EXPORT(KanayamaControls);

TrackingError tracking_error(const Pose2& reference, const Pose2& estimate) {
  const ReferenceState r{.x = reference.x, .y = reference.y, .heading = reference.heading};
  TrackingError e;
  HWY_DYNAMIC_DISPATCH(TrackingErrors)(&r, &estimate, &e, 1);
  return e;
}

VelocityCommand kanayama_control(const ReferenceState& reference, const Pose2& estimate, const TrackingGains& gains) {
  VelocityCommand command;
  HWY_DYNAMIC_DISPATCH(KanayamaControls)(&reference, &estimate, gains, &command, 1);
  return command;
}

void kanayama_controls(std::span<const ReferenceState> references, std::span<const Pose2> estimates,
                       const TrackingGains& gains, std::span<VelocityCommand> out) {
  if (estimates.size() != references.size() || out.size() != references.size())
    throw std::invalid_argument("kanayama_controls: arrays of one size");
  HWY_DYNAMIC_DISPATCH(KanayamaControls)(references.data(), estimates.data(), gains, out.data(), references.size());
}

}  // namespace formation
#endif  // HWY_ONCE
