// The dual-quaternion law (laws/dq.py): the rotation error's sign chosen by the hysteresis λ
// (a switch when λ q_w < −δ), the paper's sign (gains flipped when λ < 0) or the corrected one:
//   a* = u − K_p [log(λ q_e); p_e] − K_d [ω_e; v_e].
#include <cmath>

#include "geometry/dualquat.hpp"
#include "laws/law.hpp"

namespace dqt {

void dq_accel(const ErrorTerms& e, const double* kp, const double* kd, double delta, bool paper_sign, int& lam,
              long& switches, double* acc, double* half) {
  const double k0 = kp[0], k1 = kp[1], k2 = kp[2], k3 = kp[3], k4 = kp[4], k5 = kp[5];
  const double d0 = kd[0], d1 = kd[1], d2 = kd[2], d3 = kd[3], d4 = kd[4], d5 = kd[5];
  double th[3];
  if (lam == 0) {
    lam = e.qw >= 0.0 ? 1 : -1;
  } else if (lam * e.qw < -delta) {
    lam = -lam;
    ++switches;
  }
  if (lam > 0) rotation_log(e.qw, e.qx, e.qy, e.qz, th, half);
  else rotation_log(-e.qw, -e.qx, -e.qy, -e.qz, th, half);
  double g = 1.0;
  if (paper_sign && lam < 0) g = -1.0;
  acc[0] = e.u0 - (g * k0) * th[0] - d0 * e.we0;
  acc[1] = e.u1 - (g * k1) * th[1] - d1 * e.we1;
  acc[2] = e.u2 - (g * k2) * th[2] - d2 * e.we2;
  acc[3] = e.u3 - (g * k3) * e.p0 - d3 * e.ve0;
  acc[4] = e.u4 - (g * k4) * e.p1 - d4 * e.ve1;
  acc[5] = e.u5 - (g * k5) * e.p2 - d5 * e.ve2;
}

}  // namespace dqt
