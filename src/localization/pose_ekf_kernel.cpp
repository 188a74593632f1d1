// PoseEkf's prediction as a data-parallel kernel (docs/design.md, "The data-parallel core"): Highway compiles
// this file once per instruction set and dispatches at run time. The mean is the arc step's lanes
// (src/core/arc_step-inl.h, unicycle_arc_step's formulas), the covariance F·P·Fᵀ + G·Q·Gᵀ is written out entry
// by entry in IEEE products and sums (-ffp-contract=off): the same bits on every target, for any vector width
// and any split of the filters. PoseEkf::predict on one filter is this kernel on a range of one.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "pose_ekf_kernel.cpp"
#include <hwy/foreach_target.h>  // must come before highway.h
#include <hwy/highway.h>

#include <algorithm>
#include <cstddef>

#include "core/arc_step-inl.h"
#include "formation/localization/pose_ekf.hpp"

// Once, not per instruction set: the block's layout is every target's.
#ifndef FORMATION_POSE_EKF_KERNEL_BLOCK
#define FORMATION_POSE_EKF_KERNEL_BLOCK
namespace formation::ekf_kernel {

// Filters gathered from their objects into arrays of this many, on the stack.
constexpr std::size_t kBlock = 64;

// The pose, the covariance's upper triangle and the noise variances; the kernel overwrites them.
struct Block {
  double x[kBlock], y[kBlock], heading[kBlock], v[kBlock], omega[kBlock];
  double p00[kBlock], p01[kBlock], p02[kBlock], p11[kBlock], p12[kBlock], p22[kBlock];
  double qv[kBlock], qw[kBlock];
};

}  // namespace formation::ekf_kernel
#endif  // FORMATION_POSE_EKF_KERNEL_BLOCK

HWY_BEFORE_NAMESPACE();
namespace formation::ekf_kernel {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;
using simd::HWY_NAMESPACE::ArcChord;
using simd::HWY_NAMESPACE::ArcChordLanes;
using simd::HWY_NAMESPACE::ArcJacobianLanes;
using simd::HWY_NAMESPACE::ForLanes;
using simd::HWY_NAMESPACE::V;

// F = I but for its heading column (f0, f1) = (−dy, dx), G's last row (0, dt): each entry once, the heading
// not wrapped (the caller's wrap_angle).
template <class D>
HWY_INLINE void PredictLanes(D d, Block& b, std::size_t i, double step) {
  const V<D> dt = hn::Set(d, step);
  const V<D> v = hn::LoadU(d, b.v + i);
  const V<D> omega = hn::LoadU(d, b.omega + i);
  const V<D> heading = hn::LoadU(d, b.heading + i);
  const ArcChord<D> a = ArcChordLanes(d, heading, v, omega, dt);
  V<D> g00, g01, g10, g11;
  ArcJacobianLanes(d, a, v, dt, g00, g01, g10, g11);
  hn::StoreU(hn::Add(hn::LoadU(d, b.x + i), a.dx), d, b.x + i);
  hn::StoreU(hn::Add(hn::LoadU(d, b.y + i), a.dy), d, b.y + i);
  hn::StoreU(hn::Add(heading, hn::Mul(omega, dt)), d, b.heading + i);

  const V<D> f0 = hn::Neg(a.dy);
  const V<D> f1 = a.dx;
  const V<D> p00 = hn::LoadU(d, b.p00 + i), p01 = hn::LoadU(d, b.p01 + i), p02 = hn::LoadU(d, b.p02 + i);
  const V<D> p11 = hn::LoadU(d, b.p11 + i), p12 = hn::LoadU(d, b.p12 + i), p22 = hn::LoadU(d, b.p22 + i);
  const V<D> qv = hn::LoadU(d, b.qv + i), qw = hn::LoadU(d, b.qw + i);
  const V<D> g21 = dt;
  const V<D> two = hn::Set(d, 2.0);
  const auto sum = [](V<D> a0, V<D> a1, V<D> a2, V<D> a3, V<D> a4) {
    return hn::Add(hn::Add(hn::Add(hn::Add(a0, a1), a2), a3), a4);
  };
  hn::StoreU(sum(p00, hn::Mul(hn::Mul(two, f0), p02), hn::Mul(hn::Mul(f0, f0), p22), hn::Mul(hn::Mul(qv, g00), g00),
                 hn::Mul(hn::Mul(qw, g01), g01)),
             d, b.p00 + i);
  hn::StoreU(sum(p11, hn::Mul(hn::Mul(two, f1), p12), hn::Mul(hn::Mul(f1, f1), p22), hn::Mul(hn::Mul(qv, g10), g10),
                 hn::Mul(hn::Mul(qw, g11), g11)),
             d, b.p11 + i);
  hn::StoreU(hn::Add(sum(p01, hn::Mul(f0, p12), hn::Mul(f1, p02), hn::Mul(hn::Mul(f0, f1), p22),
                         hn::Mul(hn::Mul(qv, g00), g10)),
                     hn::Mul(hn::Mul(qw, g01), g11)),
             d, b.p01 + i);
  hn::StoreU(hn::Add(hn::Add(p02, hn::Mul(f0, p22)), hn::Mul(hn::Mul(qw, g01), g21)), d, b.p02 + i);
  hn::StoreU(hn::Add(hn::Add(p12, hn::Mul(f1, p22)), hn::Mul(hn::Mul(qw, g11), g21)), d, b.p12 + i);
  hn::StoreU(hn::Add(p22, hn::Mul(hn::Mul(qw, g21), g21)), d, b.p22 + i);
}

void Predict(Block& b, std::size_t count, double dt) {
  ForLanes(0, count, [&](auto d, std::size_t i) { PredictLanes(d, b, i, dt); });
}

}  // namespace HWY_NAMESPACE
}  // namespace formation::ekf_kernel
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <cmath>
#include <stdexcept>
#include <string>

namespace formation {

namespace ekf_kernel {
HWY_EXPORT(Predict);
}  // namespace ekf_kernel

void PoseEkf::predict(std::span<PoseEkf* const> filters, std::span<const Eigen::Vector2d> speeds, double dt) {
  if (speeds.size() != filters.size()) throw std::invalid_argument("PoseEkf::predict: arrays of one size (" + std::to_string(filters.size()) +
                                " filters, " + std::to_string(speeds.size()) + " speeds)");
  if (!std::isfinite(dt) || dt < 0.0) return;
  ekf_kernel::Block b;
  PoseEkf* gathered[ekf_kernel::kBlock];
  for (std::size_t first = 0; first < filters.size();) {
    std::size_t n = 0;
    for (; first < filters.size() && n < ekf_kernel::kBlock; ++first) {
      const Eigen::Vector2d& speed = speeds[first];
      if (!std::isfinite(speed.x()) || !std::isfinite(speed.y())) continue;  // predict()'s invalid input
      PoseEkf& f = *filters[first];
      const Eigen::Matrix3d& p = f.covariance_;
      b.x[n] = f.pose_.x();
      b.y[n] = f.pose_.y();
      b.heading[n] = f.pose_.z();
      b.v[n] = speed.x();
      b.omega[n] = speed.y();
      b.p00[n] = p(0, 0);
      b.p01[n] = p(0, 1);
      b.p02[n] = p(0, 2);
      b.p11[n] = p(1, 1);
      b.p12[n] = p(1, 2);
      b.p22[n] = p(2, 2);
      b.qv[n] = f.params_.speed_noise_std * f.params_.speed_noise_std;
      b.qw[n] = f.params_.yaw_rate_noise_std * f.params_.yaw_rate_noise_std;
      gathered[n++] = &f;
    }
    HWY_DYNAMIC_DISPATCH(ekf_kernel::Predict)(b, n, dt);
    for (std::size_t i = 0; i < n; ++i) {
      PoseEkf& f = *gathered[i];
      f.pose_ = Eigen::Vector3d(b.x[i], b.y[i], wrap_angle(b.heading[i]));
      Eigen::Matrix3d& p = f.covariance_;
      p(0, 0) = b.p00[i];
      p(1, 1) = b.p11[i];
      p(2, 2) = b.p22[i];
      p(0, 1) = p(1, 0) = b.p01[i];
      p(0, 2) = p(2, 0) = b.p02[i];
      p(1, 2) = p(2, 1) = b.p12[i];
    }
  }
}

EkfPredictStatus PoseEkf::predict(double v, double omega, double dt) {
  if (!std::isfinite(v) || !std::isfinite(omega) || !std::isfinite(dt) || dt < 0.0) {
    return EkfPredictStatus::invalid_input;
  }
  PoseEkf* const self = this;
  const Eigen::Vector2d speed(v, omega);
  predict(std::span(&self, 1), std::span(&speed, 1), dt);
  return EkfPredictStatus::ok;
}

}  // namespace formation
#endif  // HWY_ONCE
