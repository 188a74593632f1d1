#pragma once
// The UWB fix's Gauss–Newton over range sets in SIMD lanes (uwb_kernel.cpp), for uwb.cpp alone.

#include <cstddef>

namespace formation::uwb_kernel {

// A lane's status, as a double in its lane: UwbStatus's ok, degenerate_geometry and not_converged.
inline constexpr double kOk = 0.0;
inline constexpr double kDegenerate = 1.0;
inline constexpr double kNotConverged = 2.0;
// The step halvings of one iteration, and the scale the scalar loop leaves when it runs through them all.
inline constexpr int kMaxHalvings = 30;
inline constexpr double kExhaustedScale = 1.0 / 2147483648.0;  // 0.5³¹

// `count` range sets of `ranges` ranges each, range j of set i at [j·stride + i]; the start (px, py) is
// overwritten by the solution, and the residuals there, its status and its iterations are written.
struct Batch {
  std::size_t count{0};
  std::size_t ranges{0};
  std::size_t stride{0};
  const double* ax{nullptr};
  const double* ay{nullptr};
  const double* dz{nullptr};
  const double* range{nullptr};
  double* px{nullptr};
  double* py{nullptr};
  double* cost{nullptr};
  double* jxx{nullptr};
  double* jxy{nullptr};
  double* jyy{nullptr};
  double* gx{nullptr};
  double* gy{nullptr};
  double* status{nullptr};
  double* iterations{nullptr};
};

struct Options {
  int max_iterations{20};
  double step_tolerance{1e-10};
  double condition_bound{0.0};  ///< r/(1 + r)² of the minimum reciprocal condition r
};

void gauss_newton(const Batch& batch, const Options& options);

}  // namespace formation::uwb_kernel
