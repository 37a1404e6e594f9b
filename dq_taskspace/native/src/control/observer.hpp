// The disturbance observer (control/observer.py MomentumObserver): the generalized-momentum
// observer in its discrete form, one update per control step of period dt,
//   d_k = M_{k−1} (v_k − v_{k−1}) / dt + h_{k−1} − τ_{k−1}      [N·m]
//   r_k = r_{k−1} + α (d_k − r_{k−1}),   α = 1 − exp(−K_o dt)
// and the bounded estimate τ̂_ext = clip(r, ±max_ratio τ_max) taken off h (the QP's dynamics
// M q̈ + h − τ̂_ext = τ). A non-finite d_k leaves the estimate as it is.
#pragma once

#include "common.hpp"

namespace dqt {

struct Observer {
  bool on = false;
  int n = 0;
  double alpha = 0.0, inv_dt = 0.0, max_ratio = 1.0;  // α, 1/dt [1/s], the bound's fraction
  Vec bound, inv_lim;                                  // max_ratio τ_max [N·m], 1/τ_max
  Vec r, est, d, dv, h0, v0, tau;                      // raw r, bounded τ̂_ext; d_k; memory
  Mat M0;
  bool have_prev = false, have_tau = false;
  double seen = 0.0;  // max_k,i |r_i| / τ_max,i
  long bounded = 0, updates = 0;

  void init(int n_) {
    n = n_;
    for (Vec* x : {&bound, &inv_lim, &r, &est, &d, &dv, &h0, &v0, &tau}) *x = Vec::Zero(n);
    M0 = Mat::Zero(n, n);
  }

  void reset() {
    r.setZero();
    est.setZero();
    have_prev = have_tau = false;
    seen = 0.0;
    bounded = updates = 0;
  }

  // MomentumObserver.compensate: update with this step's (M, h, v), then h ← h − τ̂_ext
  void compensate(const Mat& M, Vec& h, const double* v);
  // MomentumObserver.applied: the torque commanded for the step just computed
  void applied(const double* t);
};

}  // namespace dqt
