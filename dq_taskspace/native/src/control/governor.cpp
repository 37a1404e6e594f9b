// The reference governor (governor.hpp), controller.py _govern.
#include "control/governor.hpp"

#include <algorithm>
#include <cmath>

#include "geometry/dualquat.hpp"

namespace dqt {

bool Governor::govern(const double* x, const double* xd_in, double* xg) {
  double tx[3], td[3];
  dq_translation(x, tx);
  dq_translation(xd_in, td);
  const double et = std::sqrt((tx[0] - td[0]) * (tx[0] - td[0]) + (tx[1] - td[1]) * (tx[1] - td[1]) +
                              (tx[2] - td[2]) * (tx[2] - td[2]));
  const double cq[4] = {xd_in[0], -xd_in[1], -xd_in[2], -xd_in[3]};
  double qe[4];
  qmul(cq, x, qe);
  const double er = 2.0 * std::atan2(std::sqrt(qe[1] * qe[1] + qe[2] * qe[2] + qe[3] * qe[3]), std::abs(qe[0]));
  double s = 1.0;
  if (!std::isinf(max_p) && et > max_p) s = std::min(s, max_p / et);
  if (!std::isinf(max_r) && er > max_r) s = std::min(s, max_r / er);
  if (s >= 1.0) return false;
  ++governed_steps;
  double xd[8];
  const double sg = (x[0] * xd_in[0] + x[1] * xd_in[1] + x[2] * xd_in[2] + x[3] * xd_in[3]) < 0.0 ? -1.0 : 1.0;
  for (int i = 0; i < 8; ++i) xd[i] = sg * xd_in[i];
  // sclerp(x, xd, s) = x ∘ exp(s log(x* ∘ xd))
  double xc[8], e[8], xi[6], ex[8];
  dq_conj(x, xc);
  dq_mul(xc, xd, e);
  dq_log_screw(e, xi);
  for (int i = 0; i < 6; ++i) xi[i] *= s;
  dq_exp_screw_1(xi, ex);
  dq_mul(x, ex, xg);
  return true;
}

}  // namespace dqt
