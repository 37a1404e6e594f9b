// The error terms of one pose and the law dispatch (law.hpp).
#include "laws/law.hpp"

#include <cmath>

#include "common.hpp"
#include "geometry/dualquat.hpp"

namespace dqt {

namespace {
[[gnu::always_inline]] inline ErrorTerms terms(const double* x, const double* tw, const double* xd, const double* twd,
                                              const double* dtwd) {
  const double b0 = x[0], b1 = x[1], b2 = x[2], b3 = x[3], c0 = x[4], c1 = x[5], c2 = x[6], c3 = x[7];
  const double a0 = xd[0], a1 = xd[1], a2 = xd[2], a3 = xd[3], d0 = xd[4], d1 = xd[5], d2 = xd[6], d3 = xd[7];
  const double w0 = tw[0], w1 = tw[1], w2 = tw[2], v0 = tw[3], v1 = tw[4], v2 = tw[5];
  const double o0 = twd[0], o1 = twd[1], o2 = twd[2], l0 = twd[3], l1 = twd[4], l2 = twd[5];
  const double O0 = dtwd[0], O1 = dtwd[1], O2 = dtwd[2], L0 = dtwd[3], L1 = dtwd[4], L2 = dtwd[5];
  ErrorTerms e;
  const double qw = a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3;
  const double qx = a0 * b1 - b0 * a1 - (a2 * b3 - a3 * b2);
  const double qy = a0 * b2 - b0 * a2 - (a3 * b1 - a1 * b3);
  const double qz = a0 * b3 - b0 * a3 - (a1 * b2 - a2 * b1);
  const double px = 2.0 * (b0 * c1 - c0 * b1 - (b2 * c3 - b3 * c2));
  const double py = 2.0 * (b0 * c2 - c0 * b2 - (b3 * c1 - b1 * c3));
  const double pz = 2.0 * (b0 * c3 - c0 * b3 - (b1 * c2 - b2 * c1));
  const double dx = 2.0 * (a0 * d1 - d0 * a1 - (a2 * d3 - a3 * d2));
  const double dy = 2.0 * (a0 * d2 - d0 * a2 - (a3 * d1 - a1 * d3));
  const double dz = 2.0 * (a0 * d3 - d0 * a3 - (a1 * d2 - a2 * d1));
  double R[9];
  quat_matrix(qw, qx, qy, qz, R);
  const double r00 = R[0], r01 = R[1], r02 = R[2], r10 = R[3], r11 = R[4], r12 = R[5], r20 = R[6], r21 = R[7],
               r22 = R[8];
  const double pe0 = px - (r00 * dx + r10 * dy + r20 * dz);
  const double pe1 = py - (r01 * dx + r11 * dy + r21 * dz);
  const double pe2 = pz - (r02 * dx + r12 * dy + r22 * dz);
  const double Ww0 = r00 * o0 + r10 * o1 + r20 * o2;
  const double Ww1 = r01 * o0 + r11 * o1 + r21 * o2;
  const double Ww2 = r02 * o0 + r12 * o1 + r22 * o2;
  const double Wv0 = r00 * l0 + r10 * l1 + r20 * l2 + (Ww1 * pe2 - Ww2 * pe1);
  const double Wv1 = r01 * l0 + r11 * l1 + r21 * l2 + (Ww2 * pe0 - Ww0 * pe2);
  const double Wv2 = r02 * l0 + r12 * l1 + r22 * l2 + (Ww0 * pe1 - Ww1 * pe0);
  const double Aw0 = r00 * O0 + r10 * O1 + r20 * O2;
  const double Aw1 = r01 * O0 + r11 * O1 + r21 * O2;
  const double Aw2 = r02 * O0 + r12 * O1 + r22 * O2;
  const double Av0 = r00 * L0 + r10 * L1 + r20 * L2 + (Aw1 * pe2 - Aw2 * pe1);
  const double Av1 = r01 * L0 + r11 * L1 + r21 * L2 + (Aw2 * pe0 - Aw0 * pe2);
  const double Av2 = r02 * L0 + r12 * L1 + r22 * L2 + (Aw0 * pe1 - Aw1 * pe0);
  const double we0 = w0 - Ww0, we1 = w1 - Ww1, we2 = w2 - Ww2;
  const double ve0 = v0 - Wv0, ve1 = v1 - Wv1, ve2 = v2 - Wv2;
  e.u0 = Aw0 + (Ww1 * we2 - Ww2 * we1);
  e.u1 = Aw1 + (Ww2 * we0 - Ww0 * we2);
  e.u2 = Aw2 + (Ww0 * we1 - Ww1 * we0);
  e.u3 = Av0 + (Ww1 * ve2 - Ww2 * ve1) + (Wv1 * we2 - Wv2 * we1);
  e.u4 = Av1 + (Ww2 * ve0 - Ww0 * ve2) + (Wv2 * we0 - Wv0 * we2);
  e.u5 = Av2 + (Ww0 * ve1 - Ww1 * ve0) + (Wv0 * we1 - Wv1 * we0);
  e.qw = qw;
  e.qx = qx;
  e.qy = qy;
  e.qz = qz;
  e.p0 = pe0;
  e.p1 = pe1;
  e.p2 = pe2;
  e.we0 = we0;
  e.we1 = we1;
  e.we2 = we2;
  e.ve0 = ve0;
  e.ve1 = ve1;
  e.ve2 = ve2;
  e.Ww0 = Ww0;
  e.Ww1 = Ww1;
  e.Ww2 = Ww2;
  e.r00 = r00;
  e.r01 = r01;
  e.r02 = r02;
  e.r10 = r10;
  e.r11 = r11;
  e.r12 = r12;
  e.r20 = r20;
  e.r21 = r21;
  e.r22 = r22;
  return e;
}

DQT_AVX2 ErrorTerms terms_avx2(const double* x, const double* tw, const double* xd, const double* twd,
                               const double* dtwd) {
  return terms(x, tw, xd, twd, dtwd);
}
}  // namespace

// in two copies, the baseline's and AVX2's (common.hpp: the same results bit for bit; the VEX
// encoding's three operands spare this scalar code its register copies)
ErrorTerms error_terms(const double* x, const double* tw, const double* xd, const double* twd, const double* dtwd) {
  return have_avx2() ? terms_avx2(x, tw, xd, twd, dtwd) : terms(x, tw, xd, twd, dtwd);
}

void Law::compute(const double* x, const double* tw, const double* xd, const double* twd, const double* dtwd,
                  double* acc, double& pos_err, double& rot_err) {
  const ErrorTerms e = error_terms(x, tw, xd, twd, dtwd);
  double half = -1.0;  // the rotation error's half angle, when the law computed it
  if (kind == LAW_DQ) {
    dq_accel(e, kp, kd, delta, paper_sign, lam, switches, acc, &half);
  } else if (kind == LAW_SE3) {
    se3_accel(e, kp, kd, acc);
  } else if (kind == LAW_GEODESIC) {
    geodesic_accel(e, x, tw, twd, dtwd, kp, kd, iso, acc);
  } else {
    decoupled_accel(e, kp, kd, acc);
  }
  pos_err = std::sqrt(e.p0 * e.p0 + e.p1 * e.p1 + e.p2 * e.p2);
  rot_err = 2.0 * (half >= 0.0 ? half : std::atan2(std::sqrt(e.qx * e.qx + e.qy * e.qy + e.qz * e.qz), std::abs(e.qw)));
}

}  // namespace dqt
