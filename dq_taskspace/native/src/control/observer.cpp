// The disturbance observer (observer.hpp), control/observer.py MomentumObserver.
#include "control/observer.hpp"

#include <algorithm>
#include <cmath>

namespace dqt {

// MomentumObserver.compensate: update with this step's (M, h, v), then h ← h − τ̂_ext
void Observer::compensate(const Mat& M, Vec& h, const double* v) {
  Eigen::Map<const Vec> vm(v, n);
  if (have_prev && have_tau) {
    dv = vm - v0;
    d.noalias() = M0 * dv;
    d *= inv_dt;
    d += h0;
    d -= tau;
    if (d.allFinite()) {
      r += alpha * (d - r);
      double ratio = -INF;
      for (int i = 0; i < n; ++i) ratio = std::max(ratio, std::abs(r[i]) * inv_lim[i]);
      if (ratio > seen) seen = ratio;
      if (ratio > max_ratio) {
        ++bounded;
        est = r.cwiseMax(-bound).cwiseMin(bound);
      } else {
        est = r;
      }
      ++updates;
    }
  }
  M0 = M;
  h0 = h;
  v0 = vm;
  have_prev = true;
  have_tau = false;
  h -= est;
}

// MomentumObserver.applied: the torque commanded for the step just computed
void Observer::applied(const double* t) {
  tau = Eigen::Map<const Vec>(t, n);
  have_tau = true;
}

}  // namespace dqt
