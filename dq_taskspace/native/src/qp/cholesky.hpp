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

}  // namespace dqt
