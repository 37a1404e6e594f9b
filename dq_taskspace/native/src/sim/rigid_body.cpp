// The free rigid body under a law (rigid_body.hpp).
#include "sim/rigid_body.hpp"

#include <cmath>
#include <cstring>

#include "geometry/dualquat.hpp"
#include "laws/law.hpp"
#include "trajectories/trajectory.hpp"

namespace dqt {

long rigid_simulate(Law& law, const Trajectory& traj, const double* x0, const double* w0, long n_steps, double dt,
                    double* L_t, double* L_x, double* L_w, double* L_a, double* L_xr) {
  double x[8], w[6], xd[8], twd[6], dtwd[6], xd2[8], twd2[6], dtwd2[6];
  double k1[6], k2[6], w2[6], hw[6], hw2[6], e0[8], e1[8], xe[8], x2[8], xn[8], wn[6];
  double pe, re;
  std::memcpy(x, x0, sizeof x);
  std::memcpy(w, w0, sizeof w);
  law.reset();
  const double h = dt, hh = 0.5 * dt;
  traj.eval(0.0, xd, twd, dtwd);
  for (long step = 0; step <= n_steps; ++step) {
    const double t = step * dt;
    law.compute(x, w, xd, twd, dtwd, k1, pe, re);
    std::memcpy(L_x + 8 * step, x, sizeof x);
    std::memcpy(L_w + 6 * step, w, sizeof w);
    std::memcpy(L_a + 6 * step, k1, sizeof k1);
    std::memcpy(L_xr + 8 * step, xd, sizeof xd);
    L_t[step] = t;
    if (step == n_steps) break;
    for (int i = 0; i < 6; ++i) {
      w2[i] = w[i] + h * k1[i];
      hw[i] = hh * w[i];
      hw2[i] = hh * w2[i];
    }
    dq_exp_screw_1(hw, e0);
    dq_exp_screw_1(hw2, e1);
    dq_mul(x, e0, xe);
    dq_mul(xe, e0, x2);
    traj.eval(t + h, xd2, twd2, dtwd2);
    law.compute(x2, w2, xd2, twd2, dtwd2, k2, pe, re);
    dq_mul(xe, e1, xn);
    bool finite = true;
    for (int i = 0; i < 6; ++i) {
      wn[i] = w[i] + hh * (k1[i] + k2[i]);
      finite = finite && std::isfinite(wn[i]);
    }
    for (int i = 0; i < 8; ++i) finite = finite && std::isfinite(xn[i]);
    if (!finite) return -(step + 1);
    std::memcpy(x, xn, sizeof x);
    std::memcpy(w, wn, sizeof w);
    // the next step's reference at (step + 1) dt, which need not round to t + h (the Python
    // loop evaluates both times too)
    traj.eval((step + 1) * dt, xd, twd, dtwd);
  }
  return n_steps + 1;
}

}  // namespace dqt
