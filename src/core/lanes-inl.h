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

// atan2(y, x) for finite y and x (fdlibm's __ieee754_atan2 and atan): the quotient t = |y|/|x| reduced into
// |t'| < 7/16 by one of atan's four breakpoints (7/16, 11/16, 19/16, 39/16), its odd polynomial of degree 23,
// then the quadrant. Every branch is computed and the lanes select theirs. Where fdlibm tests the exponents
// (|y/x| beyond 2⁶⁰ or, with x < 0, below 2⁻⁶⁰) the quotient's own value serves: atan(t) is then π/2 or 0 to
// rounding. y = x = 0 gives ±0 or ±π as libm does; a non-finite input gives NaN or a value without a promise.
template <class D>
HWY_INLINE V<D> Atan2(D d, V<D> y, V<D> x) {
  const V<D> one = hn::Set(d, 1.0);
  const V<D> ax = hn::Abs(x);
  const V<D> ay = hn::Abs(y);
  // |y|/|x|, with 0/0 taken as 0 (libm's atan2(±0, ±0) is ±0 or ±π, the quadrant's).
  const auto both_zero = hn::And(hn::Eq(ax, hn::Zero(d)), hn::Eq(ay, hn::Zero(d)));
  const V<D> t = hn::IfThenZeroElse(both_zero, hn::Div(ay, hn::IfThenElse(both_zero, one, ax)));
  const auto r0 = hn::Lt(t, hn::Set(d, 0.4375));
  const auto r1 = hn::Lt(t, hn::Set(d, 0.6875));
  const auto r2 = hn::Lt(t, hn::Set(d, 1.1875));
  const auto r3 = hn::Lt(t, hn::Set(d, 2.4375));
  const V<D> two = hn::Set(d, 2.0);
  const V<D> half3 = hn::Set(d, 1.5);
  // The reduced argument: t, (2t − 1)/(2 + t), (t − 1)/(t + 1), (t − 1.5)/(1 + 1.5t) or −1/t.
  V<D> num = hn::Neg(one);
  V<D> den = t;
  num = hn::IfThenElse(r3, hn::Sub(t, half3), num);
  den = hn::IfThenElse(r3, hn::Add(one, hn::Mul(half3, t)), den);
  num = hn::IfThenElse(r2, hn::Sub(t, one), num);
  den = hn::IfThenElse(r2, hn::Add(t, one), den);
  num = hn::IfThenElse(r1, hn::Sub(hn::Mul(two, t), one), num);
  den = hn::IfThenElse(r1, hn::Add(two, t), den);
  // An infinite t (x = 0) reduces to −1/∞ = −0, atan π/2; a zero one keeps its denominator finite.
  const V<D> reduced = hn::IfThenElse(r0, t, hn::Div(num, hn::IfThenElse(r0, one, den)));
  const V<D> z = hn::Mul(reduced, reduced);
  const V<D> w = hn::Mul(z, z);
  V<D> s1 = hn::Add(hn::Set(d, 4.97687799461593236017e-02), hn::Mul(w, hn::Set(d, 1.62858201153657823623e-02)));
  s1 = hn::Add(hn::Set(d, 6.66107313738753120669e-02), hn::Mul(w, s1));
  s1 = hn::Add(hn::Set(d, 9.09088713343650656196e-02), hn::Mul(w, s1));
  s1 = hn::Add(hn::Set(d, 1.42857142725034663711e-01), hn::Mul(w, s1));
  s1 = hn::Mul(z, hn::Add(hn::Set(d, 3.33333333333329318027e-01), hn::Mul(w, s1)));
  V<D> s2 = hn::Add(hn::Set(d, -5.83357013379057348645e-02), hn::Mul(w, hn::Set(d, -3.65315727442169155270e-02)));
  s2 = hn::Add(hn::Set(d, -7.69187620504482999495e-02), hn::Mul(w, s2));
  s2 = hn::Add(hn::Set(d, -1.11111104054623557880e-01), hn::Mul(w, s2));
  s2 = hn::Mul(w, hn::Add(hn::Set(d, -1.99999999998764832476e-01), hn::Mul(w, s2)));
  const V<D> poly = hn::Mul(reduced, hn::Add(s1, s2));
  // atan at the breakpoint's centre (0.5, 1, 1.5, ∞), in a high and a low part.
  V<D> hi = hn::Set(d, 1.57079632679489655800e+00);
  V<D> lo = hn::Set(d, 6.12323399573676603587e-17);
  hi = hn::IfThenElse(r3, hn::Set(d, 9.82793723247329054082e-01), hi);
  lo = hn::IfThenElse(r3, hn::Set(d, 1.39033110312309984516e-17), lo);
  hi = hn::IfThenElse(r2, hn::Set(d, 7.85398163397448278999e-01), hi);
  lo = hn::IfThenElse(r2, hn::Set(d, 3.06161699786838301793e-17), lo);
  hi = hn::IfThenElse(r1, hn::Set(d, 4.63647609000806093515e-01), hi);
  lo = hn::IfThenElse(r1, hn::Set(d, 2.26987774529616870924e-17), lo);
  const V<D> angle = hn::IfThenElse(r0, hn::Sub(reduced, poly), hn::Sub(hi, hn::Sub(hn::Sub(poly, lo), reduced)));
  // The quadrant: x < 0 (its sign bit, so −0 too) gives π − angle; y's sign bit the result's.
  const V<D> pi_lo = hn::Set(d, 1.2246467991473531772e-16);
  const V<D> behind = hn::Sub(hn::Set(d, std::numbers::pi), hn::Sub(angle, pi_lo));
  const auto x_negative = hn::Lt(hn::BitCast(hn::RebindToSigned<D>(), x), hn::Zero(hn::RebindToSigned<D>()));
  const V<D> magnitude = hn::IfThenElse(hn::RebindMask(d, x_negative), behind, angle);
  return hn::CopySign(magnitude, y);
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
