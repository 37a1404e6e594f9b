// Plain-double quaternion and dual-quaternion algebra of the compiled core (the formulas of
// geometry/dualquat.py, laws/_kernel.py and trajectories/trajectory.py, in the same order of
// operations). Quaternions [w, x, y, z]; dual quaternions x = q + ε ½ t ∘ q as 8 doubles
// [q; q°]; screws and twists [ω; v] (DESIGN.md §3). All inline, no allocation.
#pragma once

#include <cmath>

namespace dqt {

inline void qmul(const double* a, const double* b, double* r) {
  const double a0 = a[0], a1 = a[1], a2 = a[2], a3 = a[3];
  const double b0 = b[0], b1 = b[1], b2 = b[2], b3 = b[3];
  r[0] = a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3;
  r[1] = a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2;
  r[2] = a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1;
  r[3] = a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0;
}

inline void dq_mul(const double* a, const double* b, double* r) {
  double rr[4], d1[4], d2[4];
  qmul(a, b, rr);
  qmul(a, b + 4, d1);
  qmul(a + 4, b, d2);
  for (int i = 0; i < 4; ++i) {
    r[i] = rr[i];
    r[4 + i] = d1[i] + d2[i];
  }
}

inline void dq_conj(const double* x, double* r) {
  r[0] = x[0];
  r[1] = -x[1];
  r[2] = -x[2];
  r[3] = -x[3];
  r[4] = x[4];
  r[5] = -x[5];
  r[6] = -x[6];
  r[7] = -x[7];
}

// base-frame translation t = 2 q° ∘ q* (vector part)
inline void dq_translation(const double* x, double* t) {
  const double c[4] = {x[0], -x[1], -x[2], -x[3]};
  double r[4];
  qmul(x + 4, c, r);
  t[0] = 2.0 * r[1];
  t[1] = 2.0 * r[2];
  t[2] = 2.0 * r[3];
}

// x = q + ε ½ t ∘ q: the unit dual quaternion of the rotation q = [w, x, y, z] followed by the
// base-frame translation t [m] (robot/model.py dq_from_xyzquat_list, trajectory.py _pose8)
inline void pose8(const double* q, const double* t, double* x) {
  const double q0 = q[0], q1 = q[1], q2 = q[2], q3 = q[3];
  const double t0 = t[0], t1 = t[1], t2 = t[2];
  x[0] = q0;
  x[1] = q1;
  x[2] = q2;
  x[3] = q3;
  x[4] = -0.5 * (t0 * q1 + t1 * q2 + t2 * q3);
  x[5] = 0.5 * (t0 * q0 + t1 * q3 - t2 * q2);
  x[6] = 0.5 * (t1 * q0 + t2 * q1 - t0 * q3);
  x[7] = 0.5 * (t2 * q0 + t0 * q2 - t1 * q1);
}

// R (row-major, r[3 i + j] = R_ij) of the unit quaternion [w, x, y, z] (laws/_kernel.py)
inline void quat_matrix(double w, double x, double y, double z, double* r) {
  const double xx = x * x, yy = y * y, zz = z * z;
  const double xy = x * y, xz = x * z, yz = y * z;
  const double wx = w * x, wy = w * y, wz = w * z;
  r[0] = 1.0 - 2.0 * (yy + zz);
  r[1] = 2.0 * (xy - wz);
  r[2] = 2.0 * (xz + wy);
  r[3] = 2.0 * (xy + wz);
  r[4] = 1.0 - 2.0 * (xx + zz);
  r[5] = 2.0 * (yz - wx);
  r[6] = 2.0 * (xz - wy);
  r[7] = 2.0 * (yz + wx);
  r[8] = 1.0 - 2.0 * (xx + yy);
}

// Rᵀ u for the rotation of unit q (trajectory.py _rot_t)
inline void rot_t(const double* q, const double* u, double* r) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double u0 = u[0], u1 = u[1], u2 = u[2];
  const double c0 = y * u2 - z * u1, c1 = z * u0 - x * u2, c2 = x * u1 - y * u0;
  r[0] = u0 - 2.0 * (w * c0 - (y * c2 - z * c1));
  r[1] = u1 - 2.0 * (w * c1 - (z * c0 - x * c2));
  r[2] = u2 - 2.0 * (w * c2 - (x * c1 - y * c0));
}

inline void cross(const double* a, const double* b, double* r) {
  r[0] = a[1] * b[2] - a[2] * b[1];
  r[1] = a[2] * b[0] - a[0] * b[2];
  r[2] = a[0] * b[1] - a[1] * b[0];
}

// trajectory.py _exp_screw: exp(½ ξ̂), series below θ² = 1e-8
inline void traj_exp_screw(const double* xi, double* r) {
  const double w0 = xi[0], w1 = xi[1], w2 = xi[2], v0 = xi[3], v1 = xi[4], v2 = xi[5];
  const double th2 = w0 * w0 + w1 * w1 + w2 * w2;
  const double k = w0 * v0 + w1 * v1 + w2 * v2;
  double c, s, f;
  if (th2 < 1e-8) {
    c = 1.0 - th2 / 8.0;
    s = 0.5 - th2 / 48.0;
    f = -1.0 / 24.0 + th2 / 960.0;
  } else {
    const double th = std::sqrt(th2);
    c = std::cos(0.5 * th);
    s = std::sin(0.5 * th) / th;
    f = (0.5 * c - s) / th2;
  }
  r[0] = c;
  r[1] = s * w0;
  r[2] = s * w1;
  r[3] = s * w2;
  r[4] = -0.5 * k * s;
  r[5] = s * v0 + k * f * w0;
  r[6] = s * v1 + k * f * w1;
  r[7] = s * v2 + k * f * w2;
}

// dualquat.py _exp_screw_1 (used by sclerp, the governor)
inline void dq_exp_screw_1(const double* xi, double* r) {
  const double wx = xi[0], wy = xi[1], wz = xi[2], vx = xi[3], vy = xi[4], vz = xi[5];
  const double th2 = wx * wx + wy * wy + wz * wz;
  const double th = std::sqrt(th2);
  double a, b;
  if (th < 1e-4) {
    a = 0.5 - th2 / 24.0;
    b = 1.0 / 6.0 - th2 / 120.0;
  } else {
    a = (1.0 - std::cos(th)) / th2;
    b = (th - std::sin(th)) / (th2 * th);
  }
  const double cx = wy * vz - wz * vy, cy = wz * vx - wx * vz, cz = wx * vy - wy * vx;
  const double dx = wy * cz - wz * cy, dy = wz * cx - wx * cz, dz = wx * cy - wy * cx;
  const double tx = vx + a * cx + b * dx, ty = vy + a * cy + b * dy, tz = vz + a * cz + b * dz;
  const double h = 0.5 * th;
  const double qw = std::cos(h);
  const double s = 0.5 * (h > 1e-6 ? std::sin(h) / h : 1.0 - h * h / 6.0);
  const double qx = s * wx, qy = s * wy, qz = s * wz;
  r[0] = qw;
  r[1] = qx;
  r[2] = qy;
  r[3] = qz;
  r[4] = 0.5 * (-tx * qx - ty * qy - tz * qz);
  r[5] = 0.5 * (tx * qw + ty * qz - tz * qy);
  r[6] = 0.5 * (ty * qw + tz * qx - tx * qz);
  r[7] = 0.5 * (tz * qw + tx * qy - ty * qx);
}

// dualquat.py dq_log_screw for one pose: [ω, v], angle in [0, π]
inline void dq_log_screw(const double* x_in, double* xi) {
  double x[8];
  const double sg = x_in[0] < 0.0 ? -1.0 : 1.0;
  for (int i = 0; i < 8; ++i) x[i] = sg * x_in[i];
  // w = 2 quat_log(q)
  const double qw = x[0], qx = x[1], qy = x[2], qz = x[3];
  const double s = std::sqrt(qx * qx + qy * qy + qz * qz);
  double f;
  if (s >= 1e-6) {
    f = std::atan2(s, qw) / s;
  } else if (qw > 0.0) {
    f = (1.0 - s * s / (3.0 * qw * qw)) / qw;
  } else {
    f = s > 0.0 ? std::atan2(s, qw) / s : 0.0;
  }
  const double w[3] = {2.0 * f * qx, 2.0 * f * qy, 2.0 * f * qz};
  double t[3];
  dq_translation(x, t);
  const double th = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  const bool small = th < 1e-4;
  const double ts = small ? 1.0 : th;
  const double half = 0.5 * ts;
  const double c = small ? 1.0 / 12.0 + th * th / 720.0 : (1.0 - half / std::tan(half)) / (ts * ts);
  double wt[3], wwt[3];
  cross(w, t, wt);
  cross(w, wt, wwt);
  xi[0] = w[0];
  xi[1] = w[1];
  xi[2] = w[2];
  for (int i = 0; i < 3; ++i) xi[3 + i] = t[i] - 0.5 * wt[i] + c * wwt[i];
}

// laws/_kernel.py rotation_log
// (half: when not null, the rotation angle's half atan2(|q_v|, |q_w|) [rad], from the same
// atan2 where one was computed)
inline void rotation_log(double qw, double qx, double qy, double qz, double* r, double* half = nullptr) {
  const double s = std::sqrt(qx * qx + qy * qy + qz * qz);
  double f;
  if (s < 1e-9) {
    f = qw > 0.0 ? 2.0 / qw : 0.0;
    if (half) *half = std::atan2(s, std::abs(qw));
  } else {
    const double a = std::atan2(s, qw);
    f = 2.0 * a / s;
    if (half) *half = qw >= 0.0 ? a : 3.14159265358979323846 - a;  // atan2(s, −w) = π − atan2(s, w)
  }
  r[0] = f * qx;
  r[1] = f * qy;
  r[2] = f * qz;
}

}  // namespace dqt
