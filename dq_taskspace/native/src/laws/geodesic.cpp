// The geodesic law (laws/geodesic.py): rotation on SO(3)'s geodesic, translation in the base
// frame (isotropic gains, or anisotropic in the end-effector frame).
#include <cmath>

#include "geometry/dualquat.hpp"
#include "laws/law.hpp"

namespace dqt {

void geodesic_accel(const ErrorTerms& e, const double* x, const double* tw, const double* twd, const double* dtwd,
                    const double* kp, const double* kd, bool iso, double* acc) {
  const double k0 = kp[0], k1 = kp[1], k2 = kp[2], k3 = kp[3], k4 = kp[4], k5 = kp[5];
  const double d0 = kd[0], d1 = kd[1], d2 = kd[2], d3 = kd[3], d4 = kd[4], d5 = kd[5];
  double th[3];
  const double w0 = tw[0], w1 = tw[1], w2 = tw[2], v0 = tw[3], v1 = tw[4], v2 = tw[5];
  const double o0 = twd[0], o1 = twd[1], o2 = twd[2], l0 = twd[3], l1 = twd[4], l2 = twd[5];
  const double L0 = dtwd[3], L1 = dtwd[4], L2 = dtwd[5];
  if (e.qw < 0.0) rotation_log(-e.qw, -e.qx, -e.qy, -e.qz, th);
  else rotation_log(e.qw, e.qx, e.qy, e.qz, th);
  const double m0 = L0 + (o1 * l2 - o2 * l1);
  const double m1 = L1 + (o2 * l0 - o0 * l2);
  const double m2 = L2 + (o0 * l1 - o1 * l0);
  const double a0 = e.r00 * m0 + e.r10 * m1 + e.r20 * m2;
  const double a1 = e.r01 * m0 + e.r11 * m1 + e.r21 * m2;
  const double a2 = e.r02 * m0 + e.r12 * m1 + e.r22 * m2;
  const double g0 = v0 - (e.r00 * l0 + e.r10 * l1 + e.r20 * l2);
  const double g1 = v1 - (e.r01 * l0 + e.r11 * l1 + e.r21 * l2);
  const double g2 = v2 - (e.r02 * l0 + e.r12 * l1 + e.r22 * l2);
  double b0, b1, b2;
  const double p0 = e.p0, p1 = e.p1, p2 = e.p2;
  if (iso) {
    b0 = k3 * p0 + d3 * g0;
    b1 = k3 * p1 + d3 * g1;
    b2 = k3 * p2 + d3 * g2;
  } else {
    double Rs[9];
    quat_matrix(x[0], x[1], x[2], x[3], Rs);
    const double s00 = Rs[0], s01 = Rs[1], s02 = Rs[2], s10 = Rs[3], s11 = Rs[4], s12 = Rs[5], s20 = Rs[6],
                 s21 = Rs[7], s22 = Rs[8];
    const double n0 = k3 * (s00 * p0 + s01 * p1 + s02 * p2) + d3 * (s00 * g0 + s01 * g1 + s02 * g2);
    const double n1 = k4 * (s10 * p0 + s11 * p1 + s12 * p2) + d4 * (s10 * g0 + s11 * g1 + s12 * g2);
    const double n2 = k5 * (s20 * p0 + s21 * p1 + s22 * p2) + d5 * (s20 * g0 + s21 * g1 + s22 * g2);
    b0 = s00 * n0 + s10 * n1 + s20 * n2;
    b1 = s01 * n0 + s11 * n1 + s21 * n2;
    b2 = s02 * n0 + s12 * n1 + s22 * n2;
  }
  acc[0] = e.u0 - k0 * th[0] - d0 * e.we0;
  acc[1] = e.u1 - k1 * th[1] - d1 * e.we1;
  acc[2] = e.u2 - k2 * th[2] - d2 * e.we2;
  acc[3] = a0 - b0 - (w1 * v2 - w2 * v1);
  acc[4] = a1 - b1 - (w2 * v0 - w0 * v2);
  acc[5] = a2 - b2 - (w0 * v1 - w1 * v0);
}

}  // namespace dqt
