// Small dense Cholesky kernels of the torque QP (torque_qp.cpp's dposv, active_set.cpp's Schur
// form): plain loops over row-major factors of fixed capacity NMAX (Eigen's LLT of a dynamic
// 7 × 7 cost 0.2 µs here in block bookkeeping, the whole factorisation a fraction of that).
#pragma once

#include <cmath>

#include "common.hpp"

namespace dqt {

// the Cholesky factor of the n × n symmetric A (column-major, leading dimension lda; its lower
// triangle is read) into the row-major L (row stride NMAX; the diagonal holds 1 / L_jj): false
// when a pivot is not > tol × A_jj (tol = 0: LAPACK dpotrf's rule, A not positive definite).
// N > 0: n = N at compile time (the loops' trip counts fixed, unrolled by the compiler);
// N = 0: the run-time n.
template <int N = 0>
inline bool chol(const double* A, int lda, int n_rt, double* L, double tol = 0.0) {
  const int n = N > 0 ? N : n_rt;
#pragma GCC unroll 12
  for (int j = 0; j < n; ++j) {
    double* Lj = L + j * NMAX;
    const double ajj = A[j + j * lda];
    double d = ajj;
    for (int k = 0; k < j; ++k) d -= Lj[k] * Lj[k];
    if (!(d > tol * ajj)) return false;
    const double inv = 1.0 / std::sqrt(d);
    Lj[j] = inv;
#pragma GCC unroll 12
    for (int i = j + 1; i < n; ++i) {
      const double* Li = L + i * NMAX;
      double s = A[i + j * lda];
      for (int k = 0; k < j; ++k) s -= Li[k] * Lj[k];
      L[i * NMAX + j] = s * inv;
    }
  }
  return true;
}

template <int N = 0>
inline void chol_forward(const double* L, int n_rt, double* y) {  // L y ← y
  const int n = N > 0 ? N : n_rt;
#pragma GCC unroll 12
  for (int i = 0; i < n; ++i) {
    const double* Li = L + i * NMAX;
    double s = y[i];
    for (int k = 0; k < i; ++k) s -= Li[k] * y[k];
    y[i] = s * Li[i];
  }
}

template <int N = 0>
inline void chol_backward(const double* L, int n_rt, double* x) {  // Lᵀ x ← x
  const int n = N > 0 ? N : n_rt;
#pragma GCC unroll 12
  for (int i = n - 1; i >= 0; --i) {
    double s = x[i];
    for (int k = i + 1; k < n; ++k) s -= L[k * NMAX + i] * x[k];
    x[i] = s * L[i * NMAX + i];
  }
}

// The LDLᵀ factor of the n × n symmetric A (column-major, leading dimension lda; its lower
// triangle is read): the unit lower L (strictly lower part, row-major, row stride NMAX) and
// dinv = 1 / D, with the forward solve fused in: z ← L⁻¹ z. False when a pivot D_i is not > 0
// (as chol: A not positive definite). The closed form's kernel: no square root, and the rows'
// dependency chain (a pivot's reciprocal, then the next row's terms) is about half chol's.
// N as chol's.
template <int N = 0>
[[gnu::always_inline]] inline bool ldlt(const double* A, int lda, int n_rt, double* L, double* dinv, double* z) {
  const int n = N > 0 ? N : n_rt;
  double u[NMAX];  // row i of L D
#pragma GCC unroll 12
  for (int i = 0; i < n; ++i) {
    double* Li = L + i * NMAX;
#pragma GCC unroll 12
    for (int j = 0; j < i; ++j) {
      const double* Lj = L + j * NMAX;
      double s = A[i + j * lda];
      for (int k = 0; k < j; ++k) s -= u[k] * Lj[k];
      u[j] = s;
      Li[j] = s * dinv[j];
    }
    double d = A[i + i * lda], zi = z[i];
    for (int k = 0; k < i; ++k) {
      d -= u[k] * Li[k];
      zi -= Li[k] * z[k];
    }
    if (!(d > 0.0)) return false;
    dinv[i] = 1.0 / d;
    z[i] = zi;
  }
  return true;
}

// x ← L⁻ᵀ D⁻¹ z (the newest x_k last in each row's sum: one multiply-subtract per row on the
// dependency chain)
template <int N = 0>
[[gnu::always_inline]] inline void ldlt_backward(const double* L, const double* dinv, int n_rt, double* x) {
  const int n = N > 0 ? N : n_rt;
#pragma GCC unroll 12
  for (int i = n - 1; i >= 0; --i) {
    double s = x[i] * dinv[i];
    for (int k = n - 1; k > i; --k) s -= L[k * NMAX + i] * x[k];
    x[i] = s;
  }
}

// chol's factor of the same A from its LDLᵀ factor: L diag(√D), its diagonal 1 / √D_j
inline void ldlt_to_chol(const double* L, const double* dinv, int n, double* C) {
  double sd[NMAX];
  for (int j = 0; j < n; ++j) sd[j] = std::sqrt(dinv[j]);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < i; ++j) C[i * NMAX + j] = L[i * NMAX + j] / sd[j];
    C[i * NMAX + i] = sd[i];
  }
}

}  // namespace dqt
