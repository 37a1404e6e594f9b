// The SE(3) law (laws/se3.py): a* = u − K_p log_SE3(q_e, t_e = R_e p_e) − K_d [ω_e; v_e].
#include <cmath>

#include "geometry/dualquat.hpp"
#include "laws/law.hpp"

namespace dqt {

void se3_accel(const ErrorTerms& e, const double* kp, const double* kd, double* acc) {
  const double k0 = kp[0], k1 = kp[1], k2 = kp[2], k3 = kp[3], k4 = kp[4], k5 = kp[5];
  const double d0 = kd[0], d1 = kd[1], d2 = kd[2], d3 = kd[3], d4 = kd[4], d5 = kd[5];
  // se3_log_terms of (q_e, t_e = R_e p_e)
  const double te0 = e.r00 * e.p0 + e.r01 * e.p1 + e.r02 * e.p2;
  const double te1 = e.r10 * e.p0 + e.r11 * e.p1 + e.r12 * e.p2;
  const double te2 = e.r20 * e.p0 + e.r21 * e.p1 + e.r22 * e.p2;
  double qw = e.qw, qx = e.qx, qy = e.qy, qz = e.qz;
  if (qw < 0.0) {
    qw = -qw;
    qx = -qx;
    qy = -qy;
    qz = -qz;
  }
  double t[3];
  rotation_log(qw, qx, qy, qz, t);
  const double phi2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
  double c;
  if (phi2 < 1e-8) {
    c = 1.0 / 12.0 + phi2 / 720.0;
  } else {
    const double s = std::sqrt(qx * qx + qy * qy + qz * qz);
    const double half = std::atan2(s, qw);
    c = (1.0 - half * qw / s) / phi2;
  }
  const double a0 = t[1] * te2 - t[2] * te1;
  const double a1 = t[2] * te0 - t[0] * te2;
  const double a2 = t[0] * te1 - t[1] * te0;
  const double h0 = te0 - 0.5 * a0 + c * (t[1] * a2 - t[2] * a1);
  const double h1 = te1 - 0.5 * a1 + c * (t[2] * a0 - t[0] * a2);
  const double h2 = te2 - 0.5 * a2 + c * (t[0] * a1 - t[1] * a0);
  acc[0] = e.u0 - k0 * t[0] - d0 * e.we0;
  acc[1] = e.u1 - k1 * t[1] - d1 * e.we1;
  acc[2] = e.u2 - k2 * t[2] - d2 * e.we2;
  acc[3] = e.u3 - k3 * h0 - d3 * e.ve0;
  acc[4] = e.u4 - k4 * h1 - d4 * e.ve1;
  acc[5] = e.u5 - k5 * h2 - d5 * e.ve2;
}

}  // namespace dqt
