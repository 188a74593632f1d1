// The unicycle's exact arc step in lanes (docs/design.md, "The data-parallel core"): the one implementation
// of unicycle_arc_step's formulas, which the World's bodies, the pose filter's prediction over arrays and
// unicycle_arc_step itself (a range of one) run. A Highway "-inl" header, included after lanes-inl.h.

#if defined(FORMATION_CORE_ARC_STEP_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef FORMATION_CORE_ARC_STEP_INL_H_
#undef FORMATION_CORE_ARC_STEP_INL_H_
#else
#define FORMATION_CORE_ARC_STEP_INL_H_
#endif

#include <hwy/highway.h>

#include "core/lanes-inl.h"

HWY_BEFORE_NAMESPACE();
namespace formation::simd {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Below this half-angle sinc(u) and its derivative come from their series: the closed forms lose every digit
// to cancellation as u → 0, the series' truncation error is O(u⁴) ≈ 1e-16.
inline constexpr double kSeriesHalfAngle = 1e-4;

// The pose's step from (θ, v, ω) over dt: the chord v·dt·sinc(u) along the mid heading θ + u, u = ω·dt/2.
template <class D>
struct ArcChord {
  V<D> half_turn, sin_u, cos_u, sinc, cos_mid, sin_mid, dx, dy;
};

template <class D>
HWY_INLINE ArcChord<D> ArcChordLanes(D d, V<D> heading, V<D> v, V<D> omega, V<D> dt) {
  ArcChord<D> a;
  a.half_turn = hn::Mul(hn::Mul(hn::Set(d, 0.5), omega), dt);
  SinCos(d, a.half_turn, a.sin_u, a.cos_u);
  const V<D> series = hn::Sub(hn::Set(d, 1.0), hn::Div(hn::Mul(a.half_turn, a.half_turn), hn::Set(d, 6.0)));
  a.sinc =
      hn::IfThenElse(hn::Lt(hn::Abs(a.half_turn), hn::Set(d, kSeriesHalfAngle)), series, hn::Div(a.sin_u, a.half_turn));
  SinCos(d, hn::Add(heading, a.half_turn), a.sin_mid, a.cos_mid);
  const V<D> chord = hn::Mul(hn::Mul(v, dt), a.sinc);
  a.dx = hn::Mul(chord, a.cos_mid);
  a.dy = hn::Mul(chord, a.sin_mid);
  return a;
}

// The step's Jacobian with respect to (v, ω), G's first two rows (its last is (0, dt)); F is the identity but
// for its heading column (−dy, dx). ∂u/∂ω = dt/2 moves both the chord's length (through sinc u) and its
// direction (through θ + u).
template <class D>
HWY_INLINE void ArcJacobianLanes(D d, const ArcChord<D>& a, V<D> v, V<D> dt, V<D>& g00, V<D>& g01, V<D>& g10,
                                 V<D>& g11) {
  const V<D> u = a.half_turn;
  const V<D> series =
      hn::Add(hn::Div(hn::Neg(u), hn::Set(d, 3.0)), hn::Div(hn::Mul(hn::Mul(u, u), u), hn::Set(d, 30.0)));
  const V<D> closed = hn::Div(hn::Sub(hn::Mul(u, a.cos_u), a.sin_u), hn::Mul(u, u));
  const V<D> dsinc_du = hn::IfThenElse(hn::Lt(hn::Abs(u), hn::Set(d, kSeriesHalfAngle)), series, closed);
  const V<D> half = hn::Set(d, 0.5);
  const V<D> dchord_domega = hn::Mul(hn::Mul(hn::Mul(hn::Mul(v, dt), dsinc_du), half), dt);
  const V<D> dt_sinc = hn::Mul(dt, a.sinc);
  g00 = hn::Mul(dt_sinc, a.cos_mid);
  g01 = hn::Sub(hn::Mul(dchord_domega, a.cos_mid), hn::Mul(hn::Mul(a.dy, half), dt));
  g10 = hn::Mul(dt_sinc, a.sin_mid);
  g11 = hn::Add(hn::Mul(dchord_domega, a.sin_mid), hn::Mul(hn::Mul(a.dx, half), dt));
}

}  // namespace HWY_NAMESPACE
}  // namespace formation::simd
HWY_AFTER_NAMESPACE();

#endif  // FORMATION_CORE_ARC_STEP_INL_H_
