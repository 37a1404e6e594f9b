// The torque QP's cost of one step (qp/problem.py: P and p of the stacked least squares),
// TorqueQP's qp_data (torque_qp.hpp).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>

#include "qp/torque_qp.hpp"

// V4 values are passed by value only to inlined functions here: no call crosses an ABI (GCC
// warns that a 32-byte vector argument's ABI differs without AVX)
#pragma GCC diagnostic ignored "-Wpsabi"

namespace dqt {

// P, p of the stacked least squares (torque_qp.hpp):
//   P = GᵀG + w_p I,  p = Gᵀg + w_p (k_p (q − q_home) + k_d v − δ),
//   G = [W½J; √w_τ M] ((6 + n) × n),  g = [W½(J̇q̇ − a*); √w_τ h];
// false when an input is not finite (a NaN or ∞ in J, M, h, q, v, J̇q̇ or a* reaches P's
// diagonal or p). For the arm's n = 7 in two copies, the baseline's and AVX2's (common.hpp).
bool TorqueQP::qp_data(const QPInput& in) {
  if (n_ == 7) return have_avx2() ? qp_data_avx2<7>(in) : qp_data_n<7>(in);
  return n_ == 6 ? qp_data_n<6>(in) : qp_data_n<0>(in);
}

template <int N>
DQT_AVX2 bool TorqueQP::qp_data_avx2(const QPInput& in) {
  return qp_data_n<N>(in);
}

namespace {
// 4 lanes: one AVX register, or two SSE2 ones (the compiler splits each operation in two)
using V4 = double __attribute__((vector_size(32)));
using I4 = long long __attribute__((vector_size(32)));  // a shuffle's lane indices

[[gnu::always_inline]] inline V4 load4(const double* x) {  // x[0 .. 3], any alignment
  V4 r;
  std::memcpy(&r, x, sizeof r);
  return r;
}
}  // namespace

// qp_data for n = N (N > 0: fixed sizes, the loops unrolled) or the run-time n (N = 0).
// Gᵀ is held row by row in vectors of 4 lanes, Gt[k][v] = G[k, 4v .. 4v + 3] (lanes past n are
// 0), so that P's column j is a sum of rows of Gᵀ scaled by G[k, j], vectorised over the rows
// i of P and summed in the order of k: P[i, j] and P[j, i] are the same products in the same
// order, P exactly symmetric. Only the vectors up to row j's are summed; the rest of column j
// is the row j of the later columns. Then p = Gᵀg the same way.
template <int N>
bool TorqueQP::qp_data_n(const QPInput& in) {
  const int n = N > 0 ? N : n_;
  constexpr int NV = ((N > 0 ? N : NMAX) + 3) / 4;  // vectors per row of Gᵀ (the capacity's for N = 0)
  static_assert(NV <= 3, "qp_data: at most 12 joints");
  const double wp = w_posture_ * in.posture_scale, swt = sqrt_w_tau_;
  const double* Jd = in.J.data();
  const double* Md = in.M.data();
  V4 Gt[6 + 4 * NV][NV];
  double gv[6 + 4 * NV];
  if constexpr (N == 7) {
    // W½J's rows from J's columns (6 entries each, contiguous) by 4 × 4 transposes: rows 0-3
    // from the columns' entries 0-3, rows 4-5 from their entries 2-5 (rows 2-5, two kept)
    const V4 zero = {0.0, 0.0, 0.0, 0.0};
    for (int half = 0; half < 2; ++half) {    // columns 0-3, then 4-6 and a zero column
      for (int part = 0; part < 2; ++part) {  // rows 0-3, then rows 2-5
        V4 c[4];
        for (int l = 0; l < 4; ++l) {
          const int i = 4 * half + l;
          c[l] = i < N ? load4(Jd + 6 * i + 2 * part) : zero;
        }
        const V4 t0 = __builtin_shuffle(c[0], c[1], I4{0, 4, 2, 6});
        const V4 t1 = __builtin_shuffle(c[0], c[1], I4{1, 5, 3, 7});
        const V4 t2 = __builtin_shuffle(c[2], c[3], I4{0, 4, 2, 6});
        const V4 t3 = __builtin_shuffle(c[2], c[3], I4{1, 5, 3, 7});
        const int r = 2 * part;  // the first row of this part
        if (part == 0) {
          Gt[0][half] = __builtin_shuffle(t0, t2, I4{0, 1, 4, 5}) * sw_[0];
          Gt[1][half] = __builtin_shuffle(t1, t3, I4{0, 1, 4, 5}) * sw_[1];
        }
        Gt[r + 2][half] = __builtin_shuffle(t0, t2, I4{2, 3, 6, 7}) * sw_[r + 2];
        Gt[r + 3][half] = __builtin_shuffle(t1, t3, I4{2, 3, 6, 7}) * sw_[r + 3];
      }
    }
    // M symmetric (RobotTerms::state mirrors it): row k of √w_τ M is its column k (entries
    // 0-3, then 3-6 moved down a lane: no read past M's last entry)
    for (int k = 0; k < N; ++k) {
      Gt[6 + k][0] = load4(Md + N * k) * swt;
      Gt[6 + k][1] = __builtin_shuffle(load4(Md + N * k + 3), zero, I4{1, 2, 3, 4}) * swt;
    }
  } else {
    for (int k = 0; k < 6; ++k)
      for (int v = 0; v < NV; ++v)
        for (int l = 0; l < 4; ++l) Gt[k][v][l] = 4 * v + l < n ? Jd[k + 6 * (4 * v + l)] * sw_[k] : 0.0;
    for (int k = 0; k < n; ++k)
      for (int v = 0; v < NV; ++v)
        for (int l = 0; l < 4; ++l) Gt[6 + k][v][l] = 4 * v + l < n ? Md[4 * v + l + n * k] * swt : 0.0;
  }
  for (int k = 0; k < 6; ++k) gv[k] = (in.jdqd[k] - in.accel[k]) * sw_[k];
  for (int k = 0; k < n; ++k) gv[6 + k] = swt * in.h[k];
  double* P = P_.data();
  double* p = p_.data();
  auto column = [&](auto nv_c, int j) {  // P's column j (j = n: p) over its first nv vectors
    constexpr int nv = decltype(nv_c)::value;
    const int n = N > 0 ? N : n_;  // N > 0: a constant here too (fixed trip counts)
    V4 col[nv] = {};
    for (int k = 0; k < 6 + n; ++k) {
      const double b = j < n ? Gt[k][j / 4][j % 4] : gv[k];
      for (int v = 0; v < nv; ++v) col[v] += Gt[k][v] * b;
    }
    double* out = j < n ? P + n * j : p;
    for (int i = 0; i < std::min(4 * nv, n); ++i) out[i] = col[i / 4][i % 4];
    if (j < n)
      for (int i = 0; i < 4 * (nv - 1); ++i) P[j + n * i] = col[i / 4][i % 4];  // P[j, i] = P[i, j]
  };
  auto block = [&](auto nv_c) {  // the columns whose row j lies in vector nv − 1
    constexpr int nv = decltype(nv_c)::value;
    const int n = N > 0 ? N : n_;
    for (int j = 4 * (nv - 1); j < std::min(4 * nv, n); ++j) column(nv_c, j);
  };
  block(std::integral_constant<int, 1>{});
  if constexpr (NV >= 2) block(std::integral_constant<int, 2>{});
  if constexpr (NV >= 3) block(std::integral_constant<int, 3>{});
  column(std::integral_constant<int, NV>{}, n);
  double chk = 0.0;
  for (int j = 0; j < n; ++j) {
    P[j + n * j] += wp;
    double post = posture_kp_ * (in.q[j] - q_home_[j]) + posture_kd_ * in.v[j];
    if (in.posture_delta) post -= (*in.posture_delta)[j];  // the posture reference: q̈_post += δ
    p[j] += wp * post;
    chk += P[j + n * j] + p[j];
  }
  return std::isfinite(chk);
}

}  // namespace dqt
