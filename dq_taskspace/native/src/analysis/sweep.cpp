// Voxel marking of the swept volume (analysis/sweep.py, _mark_python is the reference).
//
// For every pose k and body sample m, in voxel units (voxel centres at integer coordinates):
//
//   u = R_k s_m + t_k,   c = rint(u),   f = u - c,
//   occ[c_0 stride_0 + c_1 stride_1 + c_2] = 1   when  f_0² + f_1² + f_2² <= r2_m.
//
// Every operation is the IEEE double operation the numpy reference performs, in the same order
// (u_i = ((R_i0 s_0 + R_i1 s_1) + R_i2 s_2) + t_i, |f|² = (f_0² + f_1²) + f_2²), and the module
// is compiled with -ffp-contract=off (no fused multiply-add) and -fno-trapping-math (which only
// lets the compiler vectorise the comparisons), so both mark the very same voxels.
// rint is round-half-to-even in the default rounding mode, as numpy's; it is computed as
// (u + 1.5·2^52) − 1.5·2^52, which is exactly that rounding for |u| < 2^51 (two IEEE additions,
// no libm call), and a coordinate beyond ±2^50 voxels is refused as outside the grid.
//
// A module of its own (dq_taskspace.native._sweep): no Pinocchio, no OSQP.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>

#include "../bindings/errors.hpp"

namespace py = pybind11;

namespace {

constexpr double kRound = 6755399441055744.0;  // 1.5 · 2^52
constexpr double kFar = 1125899906842624.0;    // 2^50

// rint(u) for |u| < 2^51 in the default rounding mode (round half to even)
inline double round_even(double u) {
  return (u + kRound) - kRound;  // no -ffast-math: the compiler keeps both roundings
}

using F64 = py::array_t<double, py::array::c_style | py::array::forcecast>;
using I64 = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>;
using U8 = py::array_t<std::uint8_t, py::array::c_style>;

// One pose over a block of samples (structure of arrays x, y, z, r2; n <= kBlock): per sample
// the flat index of the voxel it marks (`cell`, as a double; 0 when it marks none) and `flag`
// (1 when it marks, else 0, so that `occ[cell] |= flag` is a no-op for a miss). Branch-free and
// in doubles only, so that the compiler vectorises it. Returns the number of marks; sets
// `outside` when a marking sample lies outside the grid.
constexpr int kBlock = 512;

struct Pose {
  double r00, r01, r02, r10, r11, r12, r20, r21, r22, t0, t1, t2;
};

// Two builds of it, picked at load time: AVX2 where the CPU has it, else SSE2 (the same IEEE
// operations either way: no FMA, -ffp-contract=off).
__attribute__((target_clones("avx2", "default"))) double mark_block(const Pose& P, const double* __restrict x, const double* __restrict y,
    const double* __restrict z, const double* __restrict r2, int n, double st0, double st1,
    double ncell, double* __restrict cell, double* __restrict flag, bool& outside) {
  double hits = 0.0, out = 0.0;
  for (int m = 0; m < n; ++m) {
    const double s0 = x[m], s1 = y[m], s2 = z[m];
    double u0 = P.r00 * s0;
    u0 += P.r01 * s1;
    u0 += P.r02 * s2;
    u0 += P.t0;
    double u1 = P.r10 * s0;
    u1 += P.r11 * s1;
    u1 += P.r12 * s2;
    u1 += P.t1;
    double u2 = P.r20 * s0;
    u2 += P.r21 * s1;
    u2 += P.r22 * s2;
    u2 += P.t2;
    const double c0 = round_even(u0), c1 = round_even(u1), c2 = round_even(u2);
    const double f0 = u0 - c0, f1 = u1 - c1, f2 = u2 - c2;
    double d2 = f0 * f0;
    d2 += f1 * f1;
    d2 += f2 * f2;
    double flat = c0 * st0;
    flat += c1 * st1;
    flat += c2;  // exact: integers far below 2^53
    const bool hit = d2 <= r2[m];
    const bool inside = (flat >= 0.0) & (flat < ncell) & (std::abs(u0) < kFar) &
                        (std::abs(u1) < kFar) & (std::abs(u2) < kFar);
    const double h = hit ? 1.0 : 0.0, in = inside ? 1.0 : 0.0;
    cell[m] = inside ? flat : 0.0;  // not flat·in: NaN·0 is NaN, an index out of the grid
    flag[m] = h * in;
    hits += h;
    out += h - h * in;
  }
  if (out > 0.0) outside = true;
  return hits;
}

// Returns the number of (pose, sample) pairs that marked a voxel (for tests and statistics).
std::int64_t mark(U8 occ, F64 R, F64 t, F64 S, F64 r2, I64 strides) {
  if (R.ndim() != 3 || R.shape(1) != 3 || R.shape(2) != 3)
    throw std::invalid_argument("mark: R must be (K, 3, 3)");
  const py::ssize_t K = R.shape(0);
  if (t.ndim() != 2 || t.shape(0) != K || t.shape(1) != 3)
    throw std::invalid_argument("mark: t must be (K, 3)");
  if (S.ndim() != 2 || S.shape(1) != 3) throw std::invalid_argument("mark: S must be (M, 3)");
  const py::ssize_t M = S.shape(0);
  if (r2.ndim() != 1 || r2.shape(0) != M) throw std::invalid_argument("mark: r2 must be (M,)");
  if (strides.ndim() != 1 || strides.shape(0) != 3)
    throw std::invalid_argument("mark: strides must be (3,)");
  if (occ.ndim() != 1 || occ.shape(0) < 1)
    throw std::invalid_argument("mark: occ must be a flat, non-empty uint8 array");
  if (occ.shape(0) > std::numeric_limits<std::int32_t>::max())
    throw std::invalid_argument("mark: the grid has more cells than int32 indices");
  const double ncell = static_cast<double>(occ.shape(0));
  for (const auto& [a, name] : {std::pair{&R, "R"}, std::pair{&t, "t"}, std::pair{&S, "S"},
                                std::pair{&r2, "r2"}}) {
    const double* p = a->data();
    for (py::ssize_t i = 0; i < a->size(); ++i)
      if (!std::isfinite(p[i])) throw std::invalid_argument(std::string("mark: ") + name + " has NaN or inf");
  }
  const double* pR = R.data();
  const double* pt = t.data();
  const double* pS = S.data();
  const double* pr2 = r2.data();
  const double st0 = static_cast<double>(strides.data()[0]);
  const double st1 = static_cast<double>(strides.data()[1]);
  std::uint8_t* po = occ.mutable_data();
  std::int64_t hits = 0;
  bool outside = false;
  {
    py::gil_scoped_release release;
    std::vector<double> x(M), y(M), z(M);  // the samples as structure of arrays
    for (py::ssize_t m = 0; m < M; ++m) {
      x[m] = pS[3 * m];
      y[m] = pS[3 * m + 1];
      z[m] = pS[3 * m + 2];
    }
    std::vector<double> cell(kBlock), flag(kBlock);
    for (py::ssize_t k = 0; k < K; ++k) {
      const double* Rk = pR + 9 * k;
      const double* tk = pt + 3 * k;
      const Pose P{Rk[0], Rk[1], Rk[2], Rk[3], Rk[4], Rk[5], Rk[6], Rk[7], Rk[8],
                   tk[0], tk[1], tk[2]};
      for (py::ssize_t m0 = 0; m0 < M; m0 += kBlock) {
        const int n = static_cast<int>(std::min<py::ssize_t>(kBlock, M - m0));
        hits += static_cast<std::int64_t>(mark_block(P, x.data() + m0, y.data() + m0,
                                                     z.data() + m0, pr2 + m0, n, st0, st1, ncell,
                                                     cell.data(), flag.data(), outside));
        for (int j = 0; j < n; ++j)
          po[static_cast<std::int64_t>(cell[j])] |= static_cast<std::uint8_t>(flag[j]);
      }
    }
  }
  if (outside) throw std::out_of_range("mark: a sample fell outside the occupancy grid");
  return hits;
}

}  // namespace

PYBIND11_MODULE(_sweep, m) {
  m.doc() = "dq-taskspace swept-volume voxel marking (see sweep.cpp, analysis/sweep.py)";
  dqt::translate_invalid_argument();
  m.def("mark", &mark, py::arg("occ"), py::arg("R"), py::arg("t"), py::arg("S"), py::arg("r2"),
        py::arg("strides"),
        "Mark occ[flat index of the voxel centre nearest R_k S_m + t_k] where that centre lies "
        "within sqrt(r2_m) (voxel units); the number of marking pairs.");
}
