// The UWB fix's Gauss–Newton as a data-parallel kernel (docs/design.md, "The data-parallel core"): one range set
// a lane, Highway compiling this file once per instruction set and dispatching at run time. Every lane iterates,
// halves its step and stops by the scalar rules of uwb.cpp's gauss_newton, its own lanes masked off once it has
// stopped; its residuals are summed over its ranges in their order, in IEEE products, sums, square roots and
// quotients (-ffp-contract=off): the same bits on every target, for any vector width and any batch. The fix of one
// set (estimate_position) is this kernel on a batch of one.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "uwb_kernel.cpp"
#include <hwy/foreach_target.h>  // must come before highway.h
#include <hwy/highway.h>

#include <cstddef>
#include <limits>

#include "core/lanes-inl.h"
#include "localization/uwb_kernel.hpp"

HWY_BEFORE_NAMESPACE();
namespace formation::uwb_kernel {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;
using simd::HWY_NAMESPACE::ForLanes;
using simd::HWY_NAMESPACE::V;

template <class D>
struct Sums {
  V<D> cost, jxx, jxy, jyy, gx, gy;
};

// uwb.cpp's evaluate: Σ e², JᵀJ and Jᵀe at (px, py), the ranges in their order.
template <class D>
HWY_INLINE Sums<D> EvaluateLanes(D d, const Batch& b, std::size_t i, V<D> px, V<D> py) {
  const V<D> zero = hn::Zero(d);
  Sums<D> s{zero, zero, zero, zero, zero, zero};
  for (std::size_t j = 0; j < b.ranges; ++j) {
    const std::size_t at = j * b.stride + i;
    const V<D> dx = hn::Sub(px, hn::LoadU(d, b.ax + at));
    const V<D> dy = hn::Sub(py, hn::LoadU(d, b.ay + at));
    const V<D> dz = hn::LoadU(d, b.dz + at);
    const V<D> dist = hn::Sqrt(hn::Add(hn::Add(hn::Mul(dx, dx), hn::Mul(dy, dy)), hn::Mul(dz, dz)));
    const V<D> inverse = hn::Div(hn::Set(d, 1.0), dist);
    const V<D> e = hn::Sub(hn::LoadU(d, b.range + at), dist);
    s.cost = hn::Add(s.cost, hn::Mul(e, e));
    // At the anchor itself the range has no gradient (the scalar loop skips it).
    const auto away = hn::Gt(dist, zero);
    const V<D> ux = hn::Mul(dx, inverse);
    const V<D> uy = hn::Mul(dy, inverse);
    s.jxx = hn::IfThenElse(away, hn::Add(s.jxx, hn::Mul(ux, ux)), s.jxx);
    s.jxy = hn::IfThenElse(away, hn::Add(s.jxy, hn::Mul(ux, uy)), s.jxy);
    s.jyy = hn::IfThenElse(away, hn::Add(s.jyy, hn::Mul(uy, uy)), s.jyy);
    s.gx = hn::IfThenElse(away, hn::Add(s.gx, hn::Mul(ux, e)), s.gx);
    s.gy = hn::IfThenElse(away, hn::Add(s.gy, hn::Mul(uy, e)), s.gy);
  }
  return s;
}

template <class D>
HWY_INLINE Sums<D> Select(hn::Mask<D> m, const Sums<D>& yes, const Sums<D>& no) {
  return {hn::IfThenElse(m, yes.cost, no.cost), hn::IfThenElse(m, yes.jxx, no.jxx), hn::IfThenElse(m, yes.jxy, no.jxy),
          hn::IfThenElse(m, yes.jyy, no.jyy),   hn::IfThenElse(m, yes.gx, no.gx),   hn::IfThenElse(m, yes.gy, no.gy)};
}

// uwb.cpp's conditioned_at_least on JᵀJ, `bound` its r/(1 + r)².
template <class D>
HWY_INLINE hn::Mask<D> Conditioned(D d, const Sums<D>& s, V<D> bound) {
  const V<D> trace = hn::Add(s.jxx, s.jyy);
  const auto finite =
      hn::And(hn::Gt(trace, hn::Zero(d)), hn::Lt(trace, hn::Set(d, std::numeric_limits<double>::infinity())));
  const V<D> scale = hn::Div(hn::Set(d, 1.0), trace);
  const V<D> a = hn::Mul(s.jxx, scale);
  const V<D> c = hn::Mul(s.jyy, scale);
  const V<D> m = hn::Mul(s.jxy, scale);
  return hn::And(finite, hn::Ge(hn::Sub(hn::Mul(a, c), hn::Mul(m, m)), bound));
}

template <class D>
HWY_INLINE void GaussNewtonLanes(D d, const Batch& b, const Options& o, std::size_t i) {
  const V<D> bound = hn::Set(d, o.condition_bound);
  const V<D> tolerance = hn::Set(d, o.step_tolerance);
  const V<D> one = hn::Set(d, 1.0);
  V<D> px = hn::LoadU(d, b.px + i);
  V<D> py = hn::LoadU(d, b.py + i);
  Sums<D> s = EvaluateLanes(d, b, i, px, py);
  V<D> status = hn::Set(d, kNotConverged);
  V<D> iterations = hn::Zero(d);
  auto active = hn::FirstN(d, hn::Lanes(d));
  for (int it = 0; it < o.max_iterations && !hn::AllFalse(d, active); ++it) {
    const auto conditioned = Conditioned(d, s, bound);
    status = hn::IfThenElse(hn::AndNot(conditioned, active), hn::Set(d, kDegenerate), status);
    active = hn::And(active, conditioned);
    iterations = hn::IfThenElse(active, hn::Add(iterations, one), iterations);
    // solve_2x2 by Cramer's rule, m(1, 0) = jxy.
    const V<D> inverse_det = hn::Div(one, hn::Sub(hn::Mul(s.jxx, s.jyy), hn::Mul(s.jxy, s.jxy)));
    const V<D> sx = hn::Mul(inverse_det, hn::Sub(hn::Mul(s.jyy, s.gx), hn::Mul(s.jxy, s.gy)));
    const V<D> sy = hn::Mul(inverse_det, hn::Sub(hn::Mul(s.jxx, s.gy), hn::Mul(s.jxy, s.gx)));
    const V<D> length = hn::Sqrt(hn::Add(hn::Mul(sx, sx), hn::Mul(sy, sy)));
    const auto short_step = hn::And(active, hn::Lt(length, tolerance));
    status = hn::IfThenElse(short_step, hn::Set(d, kOk), status);
    active = hn::AndNot(short_step, active);
    // Step halving: each lane's scale where its search ended (0.5³¹ when it never did, as the scalar loop's).
    auto searching = active;
    auto improved = hn::And(active, hn::Not(active));
    V<D> ended = hn::Set(d, 0.0);
    double scale = 1.0;
    for (int h = 0; h <= kMaxHalvings; ++h, scale *= 0.5) {
      if (hn::AllFalse(d, searching)) break;
      const V<D> factor = hn::Set(d, scale);
      const V<D> tx = hn::Add(px, hn::Mul(factor, sx));
      const V<D> ty = hn::Add(py, hn::Mul(factor, sy));
      const Sums<D> trial = EvaluateLanes(d, b, i, tx, ty);
      const auto accept = hn::And(searching, hn::Le(trial.cost, s.cost));
      px = hn::IfThenElse(accept, tx, px);
      py = hn::IfThenElse(accept, ty, py);
      s = Select(accept, trial, s);
      improved = hn::Or(improved, accept);
      ended = hn::IfThenElse(accept, factor, ended);
      searching = hn::AndNot(accept, searching);
      const auto give_up = hn::And(searching, hn::Lt(hn::Mul(factor, length), tolerance));
      ended = hn::IfThenElse(give_up, factor, ended);
      searching = hn::AndNot(give_up, searching);
    }
    ended = hn::IfThenElse(searching, hn::Set(d, kExhaustedScale), ended);
    const auto done = hn::And(active, hn::Or(hn::Not(improved), hn::Lt(hn::Mul(ended, length), tolerance)));
    status = hn::IfThenElse(done, hn::Set(d, kOk), status);
    active = hn::AndNot(done, active);
  }
  status = hn::IfThenElse(Conditioned(d, s, bound), status, hn::Set(d, kDegenerate));
  hn::StoreU(px, d, b.px + i);
  hn::StoreU(py, d, b.py + i);
  hn::StoreU(s.cost, d, b.cost + i);
  hn::StoreU(s.jxx, d, b.jxx + i);
  hn::StoreU(s.jxy, d, b.jxy + i);
  hn::StoreU(s.jyy, d, b.jyy + i);
  hn::StoreU(s.gx, d, b.gx + i);
  hn::StoreU(s.gy, d, b.gy + i);
  hn::StoreU(status, d, b.status + i);
  hn::StoreU(iterations, d, b.iterations + i);
}

void GaussNewton(const Batch& b, const Options& o) {
  ForLanes(0, b.count, [&](auto d, std::size_t i) { GaussNewtonLanes(d, b, o, i); });
}

}  // namespace HWY_NAMESPACE
}  // namespace formation::uwb_kernel
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace formation::uwb_kernel {
HWY_EXPORT(GaussNewton);

void gauss_newton(const Batch& batch, const Options& options) { HWY_DYNAMIC_DISPATCH(GaussNewton)(batch, options); }
}  // namespace formation::uwb_kernel
#endif  // HWY_ONCE
