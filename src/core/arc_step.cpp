// unicycle_arc_step as the data-parallel kernels' lanes on one robot (docs/design.md, "The data-parallel
// core"): Highway compiles this file once per instruction set and dispatches at run time; the lanes
// (src/core/arc_step-inl.h) use IEEE products, sums and quotients only (-ffp-contract=off), so that the step
// has the same bits on every target, and those of the World's bodies and of PoseEkf's prediction over arrays.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "arc_step.cpp"
#include <hwy/foreach_target.h>  // must come before highway.h
#include <hwy/highway.h>

#include "core/arc_step-inl.h"
#include "formation/core/kinematics.hpp"

HWY_BEFORE_NAMESPACE();
namespace formation {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// in: x, y, θ, v, ω, dt; out: x', y', θ + ω·dt (not wrapped), dx, dy, G's (0, 0), (0, 1), (1, 0), (1, 1).
void ArcStepOne(const double* in, double* out) {
  using D = hn::CappedTag<double, 1>;
  const D d;
  const auto v = hn::Set(d, in[3]);
  const auto omega = hn::Set(d, in[4]);
  const auto dt = hn::Set(d, in[5]);
  const auto heading = hn::Set(d, in[2]);
  const simd::HWY_NAMESPACE::ArcChord<D> a = simd::HWY_NAMESPACE::ArcChordLanes(d, heading, v, omega, dt);
  simd::HWY_NAMESPACE::V<D> g00, g01, g10, g11;
  simd::HWY_NAMESPACE::ArcJacobianLanes(d, a, v, dt, g00, g01, g10, g11);
  out[0] = hn::GetLane(hn::Add(hn::Set(d, in[0]), a.dx));
  out[1] = hn::GetLane(hn::Add(hn::Set(d, in[1]), a.dy));
  out[2] = hn::GetLane(hn::Add(heading, hn::Mul(omega, dt)));
  out[3] = hn::GetLane(a.dx);
  out[4] = hn::GetLane(a.dy);
  out[5] = hn::GetLane(g00);
  out[6] = hn::GetLane(g01);
  out[7] = hn::GetLane(g10);
  out[8] = hn::GetLane(g11);
}

}  // namespace HWY_NAMESPACE
}  // namespace formation
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "formation/core/angles.hpp"

namespace formation {

HWY_EXPORT(ArcStepOne);

ArcStep unicycle_arc_step(const Eigen::Vector3d& pose, double v, double omega, double dt) {
  const double in[6]{pose.x(), pose.y(), pose.z(), v, omega, dt};
  double out[9];
  HWY_DYNAMIC_DISPATCH(ArcStepOne)(in, out);
  ArcStep step;
  // wrap_angle, exact for any angle, rather than the lanes' wrap, exact only within ±3π: the pose is the caller's.
  step.pose = Eigen::Vector3d(out[0], out[1], wrap_angle(out[2]));
  step.F << 1.0, 0.0, -out[4],  //
      0.0, 1.0, out[3],         //
      0.0, 0.0, 1.0;
  step.G << out[5], out[6],  //
      out[7], out[8],        //
      0.0, dt;
  return step;
}

}  // namespace formation
#endif  // HWY_ONCE
