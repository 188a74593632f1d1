// The SIMD building blocks the data-parallel kernels share (docs/design.md, "The data-parallel core"): sine
// and cosine, the angle wrap and the loop over lanes. A Highway "-inl" header: a kernel file includes it after
// hwy/foreach_target.h, once per instruction set. Products, sums and selects only, in files compiled with
// -ffp-contract=off, so that every lane of every target gives the same bits.

#if defined(FORMATION_CORE_LANES_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef FORMATION_CORE_LANES_INL_H_
#undef FORMATION_CORE_LANES_INL_H_
#else
#define FORMATION_CORE_LANES_INL_H_
#endif

#include <hwy/highway.h>

#include <cstddef>
#include <numbers>

HWY_BEFORE_NAMESPACE();
namespace formation::simd {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

template <class D>
using V = decltype(hn::Zero(D()));

// sin and cos of x: x = k·π/2 + r with π/2 in three parts of 33 bits (Cody–Waite: k·part is exact for
// |k| < 2²⁰, beyond which the reduction loses accuracy, never determinism), then fdlibm's __kernel_sin
// and __kernel_cos polynomials on |r| ≤ π/4 and the quadrant k mod 4.
template <class D>
HWY_INLINE void SinCos(D d, V<D> x, V<D>& sin, V<D>& cos) {
  const V<D> k = hn::Round(hn::Mul(x, hn::Set(d, 2.0 / std::numbers::pi)));
  V<D> r = hn::Sub(x, hn::Mul(k, hn::Set(d, 1.57079632673412561417e+00)));
  r = hn::Sub(r, hn::Mul(k, hn::Set(d, 6.07710050630396597660e-11)));
  r = hn::Sub(r, hn::Mul(k, hn::Set(d, 2.02226624871116645580e-21)));
  const V<D> z = hn::Mul(r, r);
  V<D> ps = hn::Add(
      hn::Set(d, 2.75573137070700676789e-06),
      hn::Mul(z, hn::Add(hn::Set(d, -2.50507602534068634195e-08), hn::Mul(z, hn::Set(d, 1.58969099521155010221e-10)))));
  ps = hn::Add(hn::Set(d, 8.33333333332248946124e-03),
               hn::Mul(z, hn::Add(hn::Set(d, -1.98412698298579493134e-04), hn::Mul(z, ps))));
  const V<D> s = hn::Add(r, hn::Mul(hn::Mul(r, z), hn::Add(hn::Set(d, -1.66666666666666324348e-01), hn::Mul(z, ps))));
  V<D> pc = hn::Add(
      hn::Set(d, -2.75573143513906633035e-07),
      hn::Mul(z, hn::Add(hn::Set(d, 2.08757232129817482790e-09), hn::Mul(z, hn::Set(d, -1.13596475577881948265e-11)))));
  pc = hn::Add(hn::Set(d, 4.16666666666666019037e-02),
               hn::Mul(z, hn::Add(hn::Set(d, -1.38888888888741095749e-03),
                                  hn::Mul(z, hn::Add(hn::Set(d, 2.48015872894767294178e-05), hn::Mul(z, pc))))));
  const V<D> c = hn::Sub(hn::Set(d, 1.0), hn::Sub(hn::Mul(hn::Set(d, 0.5), z), hn::Mul(z, hn::Mul(z, pc))));
  // k − 4·⌊k/4⌋ is exact for the integers k is.
  const V<D> quadrant = hn::Sub(k, hn::Mul(hn::Set(d, 4.0), hn::Floor(hn::Mul(k, hn::Set(d, 0.25)))));
  const auto q1 = hn::Eq(quadrant, hn::Set(d, 1.0));
  const auto q2 = hn::Eq(quadrant, hn::Set(d, 2.0));
  const auto q3 = hn::Eq(quadrant, hn::Set(d, 3.0));
  const V<D> swap_sin = hn::IfThenElse(hn::Or(q1, q3), c, s);
  const V<D> swap_cos = hn::IfThenElse(hn::Or(q1, q3), s, c);
  sin = hn::IfThenElse(hn::Or(q2, q3), hn::Neg(swap_sin), swap_sin);
  cos = hn::IfThenElse(hn::Or(q1, q2), hn::Neg(swap_cos), swap_cos);
}

// wrap_angle for |a| ≤ 3π after a step: a − 2π·round(a/2π), exact there (Sterbenz), then into (−π, π].
template <class D>
HWY_INLINE V<D> WrapAngle(D d, V<D> a) {
  const V<D> pi = hn::Set(d, std::numbers::pi);
  const V<D> two_pi = hn::Set(d, 2.0 * std::numbers::pi);
  const auto inside = hn::And(hn::Gt(a, hn::Neg(pi)), hn::Le(a, pi));
  V<D> w = hn::Sub(a, hn::Mul(hn::Round(hn::Mul(a, hn::Set(d, 0.5 / std::numbers::pi))), two_pi));
  w = hn::IfThenElse(hn::Gt(w, pi), hn::Sub(w, two_pi), w);
  w = hn::IfThenElse(hn::Le(w, hn::Neg(pi)), hn::Add(w, two_pi), w);
  return hn::IfThenElse(inside, a, w);
}

// Full vectors, then the rest one lane at a time: the same template on every lane, so the same bits.
template <class Lanes>
HWY_INLINE void ForLanes(std::size_t begin, std::size_t end, Lanes lanes) {
  const hn::ScalableTag<double> d;
  const std::size_t n = hn::Lanes(d);
  std::size_t i = begin;
  for (; i + n <= end; i += n) lanes(d, i);
  const hn::CappedTag<double, 1> one;
  for (; i < end; ++i) lanes(one, i);
}

}  // namespace HWY_NAMESPACE
}  // namespace formation::simd
HWY_AFTER_NAMESPACE();

#endif  // FORMATION_CORE_LANES_INL_H_
