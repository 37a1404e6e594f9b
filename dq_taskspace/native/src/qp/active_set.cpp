// The torque QP's dense active-set solve (torque_qp.hpp): TorqueQP's members for the steps whose
// closed form violates a row, before OSQP (issue 22 item 1).
#include <algorithm>
#include <chrono>
#include <cmath>

#include "qp/cholesky.hpp"
#include "qp/torque_qp.hpp"

namespace dqt {

// The dense active-set solve (issue 22 item 1): the iteration of refine_loop (drop the row of
// the most negative multiplier, else add the most violated row, stop at a KKT point: every row
// met to FEAS_TOL, every multiplier >= 0, the optimum of the strictly convex QP), warm-started
// from the last solved step's active set, for at most 4 n KKT solves, each by the range-space
// (Schur) form over P's Cholesky factor and the unconstrained optimum x0 = −P⁻¹p of the closed
// form (schur). OSQP + refinement run when it does not converge or a KKT system is singular.
bool TorqueQP::active_set_solve() {
  const auto t0 = std::chrono::steady_clock::now();
  if (!have_x0_) {  // no closed form this step (P's LDLᵀ failed): P's factor and −P⁻¹p here
    if (!chol(P_.data(), n_, n_, cholP_)) return false;
    x0_ = -p_;
    chol_forward(cholP_, n_, x0_.data());
    chol_backward(cholP_, n_, x0_.data());
    have_x0_ = true;
    have_cholP_ = true;
  } else if (!have_cholP_) {  // the closed form's LDLᵀ factor as L diag(√D)
    ldlt_to_chol(ldlL_, ldlDinv_, n_, cholP_);
    have_cholP_ = true;
  }
  side_ = last_side_;
  if (!active_set_loop(4 * n_)) return false;
  const double dt_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ++active_set_solves;
  last_side_ = side_;
  have_last_qdd_ = true;
  last_qdd_ = xr_;
  finish(xr_, ST_SOLVED, 0, dt_s, 0, true);
  return true;
}

// The KKT systems of the active-set solve in range-space (Schur) form over P = L Lᵀ, kept
// incrementally as rows join and leave: for the m rows act_ (row r held at its side_ bound
// b_r), V = L⁻¹ Aᵀ (a column per row), S = A P⁻¹ Aᵀ = VᵀV and A x0 − b.
void TorqueQP::schur_add(int m, int r) {
  const int n = n_;
  const double* ar = At_.data() + r * At_.rows();  // row r of A
  double* vc = schurV_ + m * NMAX;
  double ax0 = 0.0;
  for (int j = 0; j < n; ++j) {
    vc[j] = ar[j];
    ax0 += ar[j] * x0_[j];
  }
  chol_forward(cholP_, n, vc);
  act_[m] = r;
  schurB_[m] = ax0 - (side_[r] > 0 ? u_[r] : l_[r]);
  for (int d = 0; d <= m; ++d) {
    const double* vd = schurV_ + d * NMAX;
    double sv = 0.0;
    for (int j = 0; j < n; ++j) sv += vc[j] * vd[j];
    schurS_[m + d * NMAX] = sv;
    schurS_[d + m * NMAX] = sv;
  }
}

void TorqueQP::schur_drop(int m, int c) {  // row c of the m leaves; the later ones move up
  for (int k = c; k + 1 < m; ++k) {
    act_[k] = act_[k + 1];
    schurB_[k] = schurB_[k + 1];
    std::copy(schurV_ + (k + 1) * NMAX, schurV_ + (k + 2) * NMAX, schurV_ + k * NMAX);
  }
  for (int j = 0; j < m - 1; ++j)
    for (int i = 0; i < m - 1; ++i)
      schurS_[i + j * NMAX] = schurS_[(i < c ? i : i + 1) + (j < c ? j : j + 1) * NMAX];
}

// the KKT point of the m rows: S ν = A x0 − b, x = x0 − L⁻ᵀ V ν (P x + Aᵀ ν = −p, A x = b)
// into xr_ and nu_; false when S is singular to 1e-12 (dependent rows)
bool TorqueQP::schur_solve(int m) {
  const int n = n_;
  if (!chol(schurS_, NMAX, m, schurL_, 1e-12)) return false;
  std::copy(schurB_, schurB_ + m, nu_);
  chol_forward(schurL_, m, nu_);
  chol_backward(schurL_, m, nu_);
  double w[NMAX];
  for (int j = 0; j < n; ++j) {
    double s = 0.0;
    for (int c = 0; c < m; ++c) s += schurV_[c * NMAX + j] * nu_[c];
    w[j] = s;
  }
  chol_backward(cholP_, n, w);
  for (int j = 0; j < n; ++j) xr_[j] = x0_[j] - w[j];
  return true;
}

// refine_loop's iteration over the Schur-form KKT points (see active_set_solve), side_ its
// starting set
bool TorqueQP::active_set_loop(int iters) {
  const int n = n_, m2 = m_;
  int m = 0;
  for (int i = 0; i < m2; ++i)
    if (side_[i] != 0.0) {
      if (m == n) return false;
      schur_add(m++, i);
    }
  for (int it = 0; it < iters; ++it) {
    int worst = -1;
    double nu_min = INF, nu_absmax = 0.0;
    if (m == 0) {
      xr_ = x0_;
    } else {
      if (!schur_solve(m)) return false;
      worst = worst_multiplier(nu_, m, nu_min, nu_absmax);
    }
    double wmax = 0.0;
    const int wi = most_violated(wmax);
    if (m > 0 && nu_min < -1e-9 * (1.0 + nu_absmax)) {
      side_[act_[worst]] = 0.0;
      schur_drop(m--, worst);
    } else if (wmax > FEAS_TOL) {
      if (m == n) return false;
      const bool was = side_[wi] != 0.0;
      side_[wi] = Axv_[wi] - u_[wi] > l_[wi] - Axv_[wi] ? 1.0 : -1.0;
      if (was) {  // the row is held already (at its other bound): take it out first
        int c = 0;
        while (act_[c] != wi) ++c;
        schur_drop(m--, c);
      }
      schur_add(m++, wi);
    } else {
      return true;
    }
  }
  return false;
}

}  // namespace dqt
