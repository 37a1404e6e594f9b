// The decoupled law (laws/decoupled.py): rotation and translation errors fed back separately.
#include <cmath>

#include "geometry/dualquat.hpp"
#include "laws/law.hpp"

namespace dqt {

void decoupled_accel(const ErrorTerms& e, const double* kp, const double* kd, double* acc) {
  const double k0 = kp[0], k1 = kp[1], k2 = kp[2], k3 = kp[3], k4 = kp[4], k5 = kp[5];
  const double d0 = kd[0], d1 = kd[1], d2 = kd[2], d3 = kd[3], d4 = kd[4], d5 = kd[5];
  double th[3];
  if (e.qw < 0.0) rotation_log(-e.qw, -e.qx, -e.qy, -e.qz, th);
  else rotation_log(e.qw, e.qx, e.qy, e.qz, th);
  const double p0 = e.p0, p1 = e.p1, p2 = e.p2, e0 = e.we0, e1 = e.we1, e2 = e.we2;
  const double s0 = e.ve0 - (e1 * p2 - e2 * p1);
  const double s1 = e.ve1 - (e2 * p0 - e0 * p2);
  const double s2 = e.ve2 - (e0 * p1 - e1 * p0);
  const double a0 = -k0 * th[0] - d0 * e0;
  const double a1 = -k1 * th[1] - d1 * e1;
  const double a2 = -k2 * th[2] - d2 * e2;
  acc[0] = e.u0 + a0;
  acc[1] = e.u1 + a1;
  acc[2] = e.u2 + a2;
  acc[3] = e.u3 - k3 * p0 - d3 * s0 + (a1 * p2 - a2 * p1) + (e1 * s2 - e2 * s1);
  acc[4] = e.u4 - k4 * p1 - d4 * s1 + (a2 * p0 - a0 * p2) + (e2 * s0 - e0 * s2);
  acc[5] = e.u5 - k5 * p2 - d5 * s2 + (a0 * p1 - a1 * p0) + (e0 * s1 - e1 * s0);
}

}  // namespace dqt
