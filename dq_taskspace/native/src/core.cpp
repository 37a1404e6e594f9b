// The compiled control step and closed-loop simulation of dq-taskspace (issue 14).
//
// One call per control step does what the Python reference path does with ~60 calls:
//
//   State     pinocchio::computeAllTerms, updateFramePlacement, LOCAL frame Jacobian, velocity
//             and acceleration (robot/model.py: Robot.state), mass matrix symmetrised;
//   sign      the pose's sign kept continuous along the run (control/controller.py);
//   observer  the generalized-momentum disturbance observer, its bounded estimate taken off h
//             (control/observer.py);
//   reference the four trajectory kinds (reference/trajectory.py, the same formulas) and the
//             joint route's path with its forward kinematics (reference/joint_route.py);
//   governor  the reference governor and its posture-weight filter (controller.py);
//   law       dq (λ hysteresis, corrected or paper sign), se3, geodesic, decoupled (laws/);
//   QP        the stacked least-squares data P = GᵀG, p = Gᵀr (with the joint route's posture
//             reference when there is one), the limit-keeping acceleration
//             bounds, OSQP's update + warm-started solve, the exact active-set refinement, the
//             torque check and the safe-torque fallback (qp/torque_qp.py), step for step.
//
// Frames and orders are those of DESIGN.md §3: quaternions [w, x, y, z], dual quaternion
// x = q + ε ½ t ∘ q, 6-vectors [angular; linear] (Pinocchio's [linear; angular] is swapped
// where it is read, here only). Every formula below is a transcription of the Python module
// named beside it, kept in the same order of operations where that is cheap, so the two agree
// to round-off (tests/unit/test_native.py).
//
// OSQP: the osqp wheel's own C library (ext_builtin) is loaded with dlopen from the path
// Python gives, and its public C API (osqp_setup, osqp_update_data_vec, osqp_update_data_mat,
// osqp_warm_start, osqp_solve) is called through function pointers: the very build the
// Python path calls, so both see the same iterates. The version string and the settings
// layout are checked before the first use.
//
// No allocation after construction: every buffer is sized once; the KKT systems of the
// refinement use fixed-capacity Eigen matrices.

#include <dlfcn.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

extern "C" {
#include "osqp.h"
}

#include "motion.hpp"
#include "robot.hpp"

namespace py = pybind11;

namespace dqt {

constexpr int NMAX = 12;        // largest nv supported (fixed-capacity KKT buffers)
constexpr int KMAX = 3 * NMAX;  // n + m with m <= 2n active rows
using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;
using KMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, KMAX, KMAX>;
using KVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, KMAX, 1>;
using NMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, NMAX, NMAX>;
using NVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, NMAX, 1>;
constexpr double INF = std::numeric_limits<double>::infinity();
constexpr double NaN = std::numeric_limits<double>::quiet_NaN();

// constants of qp/torque_qp.py
constexpr double TAU_VIOLATION_TOL = 1e-3;
constexpr int REFINE_ITERS = 8;
constexpr double FEAS_TOL = 1e-8;

// ------------------------------------------------------------------------------------------
// OSQP C API, resolved from the osqp wheel's library
// ------------------------------------------------------------------------------------------
struct OsqpApi {
  void* handle = nullptr;
  decltype(&::osqp_version) version = nullptr;
  decltype(&::osqp_set_default_settings) set_default_settings = nullptr;
  decltype(&::osqp_setup) setup = nullptr;
  decltype(&::osqp_update_data_vec) update_data_vec = nullptr;
  decltype(&::osqp_update_data_mat) update_data_mat = nullptr;
  decltype(&::osqp_warm_start) warm_start = nullptr;
  decltype(&::osqp_solve) solve = nullptr;
  decltype(&::osqp_cleanup) cleanup = nullptr;

  explicit OsqpApi(const std::string& path) {
    handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) throw std::runtime_error("cannot load the OSQP library " + path + ": " + dlerror());
    auto get = [&](const char* name) {
      void* f = dlsym(handle, name);
      if (!f) throw std::runtime_error(std::string("OSQP library has no symbol ") + name);
      return f;
    };
    version = reinterpret_cast<decltype(version)>(get("osqp_version"));
    set_default_settings = reinterpret_cast<decltype(set_default_settings)>(get("osqp_set_default_settings"));
    setup = reinterpret_cast<decltype(setup)>(get("osqp_setup"));
    update_data_vec = reinterpret_cast<decltype(update_data_vec)>(get("osqp_update_data_vec"));
    update_data_mat = reinterpret_cast<decltype(update_data_mat)>(get("osqp_update_data_mat"));
    warm_start = reinterpret_cast<decltype(warm_start)>(get("osqp_warm_start"));
    solve = reinterpret_cast<decltype(solve)>(get("osqp_solve"));
    cleanup = reinterpret_cast<decltype(cleanup)>(get("osqp_cleanup"));
    // the settings struct of the headers compiled against must be the library's: its
    // defaults (osqp_api_constants.h) land in the fields they name
    OSQPSettings s;
    std::memset(&s, 0, sizeof(s));
    set_default_settings(&s);
    if (s.max_iter != OSQP_MAX_ITER || s.eps_abs != OSQP_EPS_ABS || s.check_termination != OSQP_CHECK_TERMINATION ||
        s.polish_refine_iter != OSQP_POLISH_REFINE_ITER || s.delta != OSQP_DELTA || s.time_limit != OSQP_TIME_LIMIT) {
      throw std::runtime_error("the OSQP library's settings layout differs from the headers compiled against");
    }
  }
  ~OsqpApi() {
    if (handle) dlclose(handle);
  }
};

// ------------------------------------------------------------------------------------------
// plain-double dual-quaternion helpers (laws/_kernel.py, reference/trajectory.py,
// geometry/dualquat.py)
// ------------------------------------------------------------------------------------------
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

// pose8 (q + ε ½ t ∘ q) and quat_matrix are robot.hpp's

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
inline void rotation_log(double qw, double qx, double qy, double qz, double* r) {
  const double s = std::sqrt(qx * qx + qy * qy + qz * qz);
  double f;
  if (s < 1e-9) {
    f = qw > 0.0 ? 2.0 / qw : 0.0;
  } else {
    f = 2.0 * std::atan2(s, qw) / s;
  }
  r[0] = f * qx;
  r[1] = f * qy;
  r[2] = f * qz;
}

// laws/_kernel.py error_terms: the 31 error quantities of one pose
struct ErrorTerms {
  double qw, qx, qy, qz, p0, p1, p2, we0, we1, we2, ve0, ve1, ve2, u0, u1, u2, u3, u4, u5, Ww0, Ww1, Ww2;
  double r00, r01, r02, r10, r11, r12, r20, r21, r22;
};

inline ErrorTerms error_terms(const double* x, const double* tw, const double* xd, const double* twd,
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

// ------------------------------------------------------------------------------------------
// the joint route's path (reference/joint_route.py JointPath): q(t) = q₀ + s(t) Δq, all joints
// on one time scaling s (half-sine acceleration phases, cruise, mirrored deceleration)
// ------------------------------------------------------------------------------------------
struct JointProfile {
  int n = 0;
  bool still = true;                              // no motion (duration 0): the goal, at rest
  double V = 1.0, A = 1.0, ta = 0.0, tc = 0.0, k = 1.0;  // _Scaling
  double q0[NMAX] = {}, dq[NMAX] = {}, q1[NMAX] = {};   // start, goal − start, goal [rad]

  // JointPath.duration [s]
  double duration() const { return still ? 0.0 : (2.0 * ta + tc) / k; }

  // _profile: (s, ṡ, s̈) at t [s], s held at 0 before and 1 after the motion
  void profile(double t, double& s, double& sd, double& sdd) const {
    const double u = k * t;
    const double T = 2.0 * ta + tc;
    if (u <= 0.0) {
      s = sd = sdd = 0.0;
      return;
    }
    if (u >= T) {
      s = 1.0;
      sd = sdd = 0.0;
      return;
    }
    const double c = A * ta / M_PI;
    const double w = M_PI / ta;
    if (u < ta) {
      s = c * (u - std::sin(w * u) / w);
      sd = c * (1.0 - std::cos(w * u));
      sdd = A * std::sin(w * u);
    } else if (u <= ta + tc) {
      s = 0.5 * V * ta + V * (u - ta);
      sd = V;
      sdd = 0.0;
    } else {
      const double r = T - u;
      s = 1.0 - c * (r - std::sin(w * r) / w);
      sd = c * (1.0 - std::cos(w * r));
      sdd = -A * std::sin(w * r);
    }
    sd = k * sd;
    sdd = k * k * sdd;
  }

  // JointPath.posture: (q, q̇, q̈) [rad, rad/s, rad/s²] at t
  void posture(double t, double* q, double* v, double* a) const {
    if (still) {
      for (int i = 0; i < n; ++i) {
        q[i] = q1[i];
        v[i] = a[i] = 0.0;
      }
      return;
    }
    double s, sd, sdd;
    profile(t, s, sd, sdd);
    for (int i = 0; i < n; ++i) {
      q[i] = q0[i] + s * dq[i];
      v[i] = sd * dq[i];
      a[i] = sdd * dq[i];
    }
  }
};

// ------------------------------------------------------------------------------------------
// references (reference/trajectory.py; the joint route's JointPath above)
// ------------------------------------------------------------------------------------------
enum TrajKind { TRAJ_POSE = 0, TRAJ_LINE = 1, TRAJ_CIRCLE = 2, TRAJ_FIGURE8 = 3, TRAJ_JOINT = 4, TRAJ_CONST = 5 };

struct Trajectory {
  int kind = TRAJ_POSE;
  double ramp = 0.0;
  double xs[8] = {}, xt[8] = {}, xend[8] = {}, xi[6] = {};           // pose
  double q[4] = {}, t0[3] = {}, u[3] = {}, ub[3] = {};               // line (q, t0 also planar)
  double e1[3] = {}, e2[3] = {}, r = 0.0, w0 = 0.0, tilt = 0.0;      // planar
  JointProfile path;                                                 // joint: the path,
  RobotTerms* fk = nullptr;                                          // its arm's kinematics,
  std::vector<double> xref;                                          // sign references (4 each)
  int n_ref = 0;

  // _warp: time warp g with speed ramped 0 -> 1 (minimum jerk) over ramp
  static void warp(double t, double ramp, double& g, double& gd, double& gdd) {
    if (ramp == 0.0) {
      g = t;
      gd = 1.0;
      gdd = 0.0;
      return;
    }
    if (t <= 0.0) {
      g = gd = gdd = 0.0;
      return;
    }
    if (t >= ramp) {
      g = t - 0.5 * ramp;
      gd = 1.0;
      gdd = 0.0;
      return;
    }
    const double u = t / ramp, u2 = u * u;
    g = ramp * u2 * u2 * (2.5 + u * (-3.0 + u));
    gd = u2 * u * (10.0 + u * (-15.0 + 6.0 * u));
    gdd = 30.0 * u2 * (1.0 - u) * (1.0 - u) / ramp;
  }

  void eval(double t, double* x8, double* tw, double* dtw) const {
    if (kind == TRAJ_CONST) {  // rigid_body.constant_reference: the pose xs at rest
      std::memcpy(x8, xs, 8 * sizeof(double));
      for (int i = 0; i < 6; ++i) tw[i] = dtw[i] = 0.0;
      return;
    }
    if (kind == TRAJ_JOINT) {  // JointPath.__call__: FK of the path, sign from the table
      double qj[NMAX], vj[NMAX], aj[NMAX];
      path.posture(t, qj, vj, aj);
      fk->motion(qj, vj, aj, x8, tw, dtw);
      const double T = path.duration();
      int i = 0;
      if (T != 0.0) {
        const double j = std::nearbyint(t / T * n_ref);  // Python's round: half to even
        i = j <= 0.0 ? 0 : (j >= n_ref ? n_ref : static_cast<int>(j));
      }
      const double* xr = xref.data() + 4 * i;
      if (x8[0] * xr[0] + x8[1] * xr[1] + x8[2] * xr[2] + x8[3] * xr[3] < 0.0) {
        for (int c = 0; c < 8; ++c) x8[c] = -x8[c];
      }
      return;
    }
    if (kind == TRAJ_POSE) {
      const double* src = nullptr;
      if (ramp == 0.0) {
        src = xt;
      } else {
        const double u_ = t / ramp;
        if (u_ <= 0.0) src = xs;
        else if (u_ >= 1.0) src = xend;
        if (!src) {
          const double u2 = u_ * u_;
          const double s = u2 * u_ * (10.0 + u_ * (-15.0 + 6.0 * u_));
          const double ds = 30.0 * u2 * (1.0 - u_) * (1.0 - u_) / ramp;
          const double dds = 60.0 * u_ * (1.0 + u_ * (-3.0 + 2.0 * u_)) / (ramp * ramp);
          double sxi[6], e[8];
          for (int i = 0; i < 6; ++i) sxi[i] = s * xi[i];
          traj_exp_screw(sxi, e);
          dq_mul(xs, e, x8);
          for (int i = 0; i < 6; ++i) {
            tw[i] = ds * xi[i];
            dtw[i] = dds * xi[i];
          }
          return;
        }
      }
      std::memcpy(x8, src, 8 * sizeof(double));
      std::fill(tw, tw + 6, 0.0);
      std::fill(dtw, dtw + 6, 0.0);
      return;
    }
    double g, gd, gdd;
    warp(t, ramp, g, gd, gdd);
    if (kind == TRAJ_LINE) {
      const double p[3] = {t0[0] + u[0] * g, t0[1] + u[1] * g, t0[2] + u[2] * g};
      pose8(q, p, x8);
      tw[0] = tw[1] = tw[2] = 0.0;
      dtw[0] = dtw[1] = dtw[2] = 0.0;
      for (int i = 0; i < 3; ++i) {
        tw[3 + i] = ub[i] * gd;
        dtw[3 + i] = ub[i] * gdd;
      }
      return;
    }
    // planar: circle or figure eight
    const double th = w0 * g, thd = w0 * gd, thdd = w0 * gdd;
    double a, b, da, db, dda, ddb;
    if (kind == TRAJ_CIRCLE) {
      const double c = std::cos(th), s = std::sin(th);
      a = c - 1.0;
      b = s;
      da = -s;
      db = c;
      dda = -c;
      ddb = -s;
    } else {
      const double s = std::sin(th), c = std::cos(th);
      const double s2 = std::sin(2.0 * th), c2 = std::cos(2.0 * th);
      a = s;
      b = 0.5 * s2;
      da = c;
      db = c2;
      dda = -s;
      ddb = -2.0 * s2;
    }
    const double va = da * thd, vb = db * thd;
    const double aa = dda * thd * thd + da * thdd;
    const double ab = ddb * thd * thd + db * thdd;
    double pos[3], vel[3], acc[3];
    for (int i = 0; i < 3; ++i) {
      pos[i] = t0[i] + r * (a * e1[i] + b * e2[i]);
      vel[i] = r * (va * e1[i] + vb * e2[i]);
      acc[i] = r * (aa * e1[i] + ab * e2[i]);
    }
    const double A = tilt;
    const double sn = std::sin(th), cs = std::cos(th);
    const double al = A * sn, be = A * (1.0 - cs);
    const double ald = A * cs * thd;
    const double bed = A * sn * thd;
    const double aldd = A * (cs * thdd - sn * thd * thd);
    const double bedd = A * (sn * thdd + cs * thd * thd);
    const double ca = std::cos(0.5 * al), sa = std::sin(0.5 * al);
    const double cb = std::cos(0.5 * be), sb = std::sin(0.5 * be);
    const double rq[4] = {ca * cb, sa * cb, -sa * sb, ca * sb};
    double qd[4];
    qmul(q, rq, qd);
    const double cB = std::cos(be), sB = std::sin(be);
    const double om[3] = {ald * cB, -ald * sB, bed};
    const double dom[3] = {aldd * cB - ald * bed * sB, -aldd * sB - ald * bed * cB, bedd};
    double v[3], ra[3], wv[3];
    rot_t(qd, vel, v);
    rot_t(qd, acc, ra);
    cross(om, v, wv);
    pose8(qd, pos, x8);
    for (int i = 0; i < 3; ++i) {
      tw[i] = om[i];
      tw[3 + i] = v[i];
      dtw[i] = dom[i];
      dtw[3 + i] = ra[i] - wv[i];
    }
  }
};

// ------------------------------------------------------------------------------------------
// laws (laws/dq.py, se3.py, geodesic.py, decoupled.py)
// ------------------------------------------------------------------------------------------
enum LawKind { LAW_DQ = 0, LAW_SE3 = 1, LAW_GEODESIC = 2, LAW_DECOUPLED = 3 };

struct Law {
  int kind = LAW_DQ;
  double kp[6] = {}, kd[6] = {};
  double delta = 0.2;
  bool paper_sign = false;
  bool iso = true;  // geodesic: isotropic translation gains
  int lam = 0;
  long switches = 0;

  void reset() {
    lam = 0;
    switches = 0;
  }

  // desired body-twist derivative (6) and the error report (|p_e| [m], angle [rad])
  void compute(const double* x, const double* tw, const double* xd, const double* twd, const double* dtwd,
               double* acc, double& pos_err, double& rot_err) {
    const ErrorTerms e = error_terms(x, tw, xd, twd, dtwd);
    const double k0 = kp[0], k1 = kp[1], k2 = kp[2], k3 = kp[3], k4 = kp[4], k5 = kp[5];
    const double d0 = kd[0], d1 = kd[1], d2 = kd[2], d3 = kd[3], d4 = kd[4], d5 = kd[5];
    double th[3];
    if (kind == LAW_DQ) {
      if (lam == 0) {
        lam = e.qw >= 0.0 ? 1 : -1;
      } else if (lam * e.qw < -delta) {
        lam = -lam;
        ++switches;
      }
      if (lam > 0) rotation_log(e.qw, e.qx, e.qy, e.qz, th);
      else rotation_log(-e.qw, -e.qx, -e.qy, -e.qz, th);
      double g = 1.0;
      if (paper_sign && lam < 0) g = -1.0;
      acc[0] = e.u0 - (g * k0) * th[0] - d0 * e.we0;
      acc[1] = e.u1 - (g * k1) * th[1] - d1 * e.we1;
      acc[2] = e.u2 - (g * k2) * th[2] - d2 * e.we2;
      acc[3] = e.u3 - (g * k3) * e.p0 - d3 * e.ve0;
      acc[4] = e.u4 - (g * k4) * e.p1 - d4 * e.ve1;
      acc[5] = e.u5 - (g * k5) * e.p2 - d5 * e.ve2;
    } else if (kind == LAW_SE3) {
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
    } else if (kind == LAW_GEODESIC) {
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
    } else {  // decoupled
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
    pos_err = std::sqrt(e.p0 * e.p0 + e.p1 * e.p1 + e.p2 * e.p2);
    rot_err = 2.0 * std::atan2(std::sqrt(e.qx * e.qx + e.qy * e.qy + e.qz * e.qz), std::abs(e.qw));
  }
};

// ------------------------------------------------------------------------------------------
// the disturbance observer (control/observer.py MomentumObserver): the generalized-momentum
// observer in its discrete form, one update per control step of period dt,
//   d_k = M_{k−1} (v_k − v_{k−1}) / dt + h_{k−1} − τ_{k−1}      [N·m]
//   r_k = r_{k−1} + α (d_k − r_{k−1}),   α = 1 − exp(−K_o dt)
// and the bounded estimate τ̂_ext = clip(r, ±max_ratio τ_max) taken off h (the QP's dynamics
// M q̈ + h − τ̂_ext = τ). A non-finite d_k leaves the estimate as it is.
// ------------------------------------------------------------------------------------------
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
  void compensate(const Mat& M, Vec& h, const double* v) {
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
  void applied(const double* t) {
    tau = Eigen::Map<const Vec>(t, n);
    have_tau = true;
  }
};

// ------------------------------------------------------------------------------------------
// the output block shared with Python (one numpy view, written by every step)
// ------------------------------------------------------------------------------------------
struct Layout {
  int n;
  int tau, qdd, accel, x, x_d, twist_d, dtwist_d, x_gov, active, twist, scalars, size;
  explicit Layout(int n_) : n(n_) {
    int o = 0;
    tau = o; o += n;
    qdd = o; o += n;
    accel = o; o += 6;
    x = o; o += 8;
    x_d = o; o += 8;
    twist_d = o; o += 6;
    dtwist_d = o; o += 6;
    x_gov = o; o += 8;
    active = o; o += n;
    twist = o; o += 6;
    scalars = o; o += 20;
    size = o;
  }
};
// indices inside the scalar block
enum Scalar {
  S_STATUS = 0, S_OSQP_STATUS, S_ITERATIONS, S_SOLVE_TIME, S_FALLBACK, S_POS_ERR, S_ROT_ERR, S_GOVERNED,
  S_LAMBDA, S_SWITCHES, S_STEPS, S_FALLBACKS, S_SOLVES, S_SKIPPED, S_GOVERNED_STEPS, S_GOV_FILTER,
  S_ACTIVE_TORQUE, S_ACTIVE_JOINT,  // the refined active set has torque / joint-limit rows
  S_INACCURATES                     // steps returned with status "inaccurate"
};
// status codes (Python maps them to QPResult.status strings)
enum Status {
  ST_SOLVED = 0, ST_SOLVED_REFINED = 1, ST_FB_NONFINITE = 2, ST_FB_TORQUE_SOLVED = 3,
  ST_FB_TORQUE_REFINED = 4, ST_FB_OSQP = 5,  // + OSQP status value in S_OSQP_STATUS
  ST_INACCURATE = 6, ST_FB_TORQUE_INACCURATE = 7
};

// new numpy arrays (copies) of a vector and of a matrix (row-major, numpy's order)
inline py::array_t<double> to_numpy(const double* x, Eigen::Index size) {
  py::array_t<double> a(size);
  std::memcpy(a.mutable_data(), x, size * sizeof(double));
  return a;
}

inline py::array_t<double> to_numpy(const Mat& m) {
  py::array_t<double> a({m.rows(), m.cols()});
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(a.mutable_data(), m.rows(),
                                                                                       m.cols()) = m;
  return a;
}

// ------------------------------------------------------------------------------------------
// the controller: State + sign + reference + governor + law + torque QP
// ------------------------------------------------------------------------------------------
// Per control step of a simulate (jobs/compare.py _StepProbe, its Python twin): the time, whether
// the QP fell back or had a torque or joint-limit row active, the demand |a*| and the miss
// |J q̈ + J̇ q̇ − a*| of the body-twist derivative (LOCAL, the controller's model) [rad/s², m/s²].
// Sized once before the loop (no allocation in it).
struct StepProbe {
  std::vector<double> t, demand, miss;
  std::vector<uint8_t> active;
  long n = 0;

  void reset(long capacity) {
    t.assign(capacity, NaN);
    demand.assign(capacity, 0.0);
    miss.assign(capacity, 0.0);
    active.assign(capacity, 0);
    n = 0;
  }

  void record(double tk, const double* o, const Layout& L, const Mat& J, const double* jdqd) {
    if (n >= static_cast<long>(t.size())) return;
    const double* os = o + L.scalars;
    const double* a = o + L.accel;
    const double* qdd = o + L.qdd;
    double dd = 0.0, mm = 0.0;
    for (int i = 0; i < 6; ++i) {
      double s = 0.0;
      for (Eigen::Index j = 0; j < J.cols(); ++j) s += J(i, j) * qdd[j];
      const double d = (s + jdqd[i]) - a[i];
      dd += a[i] * a[i];
      mm += d * d;
    }
    t[n] = tk;
    active[n] = (os[S_FALLBACK] != 0.0 || os[S_ACTIVE_TORQUE] != 0.0 || os[S_ACTIVE_JOINT] != 0.0) ? 1 : 0;
    demand[n] = std::sqrt(dd);
    miss[n] = std::sqrt(mm);
    ++n;
  }
};

// ------------------------------------------------------------------------------------------
// the configuration dicts of native/__init__.py (_law_config, _trajectory_config)
// ------------------------------------------------------------------------------------------
inline std::vector<double> cfg_vec(const py::dict& cfg, const char* key, int size) {
  auto a = py::cast<std::vector<double>>(cfg[key]);
  if (static_cast<int>(a.size()) != size)
    throw std::invalid_argument(std::string("config ") + key + ": expected " + std::to_string(size));
  return a;
}

inline void cfg_copy(const py::dict& cfg, const char* key, double* dst, int size) {
  auto a = cfg_vec(cfg, key, size);
  std::copy(a.begin(), a.end(), dst);
}

inline void read_law(const py::dict& cfg, Law& law) {
  law.kind = static_cast<int>(py::cast<long>(cfg["law_kind"]));
  cfg_copy(cfg, "kp", law.kp, 6);
  cfg_copy(cfg, "kd", law.kd, 6);
  law.delta = py::cast<double>(cfg["delta"]);
  law.paper_sign = py::cast<long>(cfg["paper_sign"]) != 0;
  law.iso = py::cast<long>(cfg["iso"]) != 0;
}

// kind, ramp and the data of a pose, line, circle or figure-eight trajectory (not the joint
// route, whose kinematics the Controller owns) or of a constant pose (TRAJ_CONST: "xs")
inline void read_cartesian_trajectory(const py::dict& cfg, Trajectory& tr) {
  tr.kind = static_cast<int>(py::cast<long>(cfg["traj_kind"]));
  tr.ramp = py::cast<double>(cfg["ramp"]);
  if (tr.kind == TRAJ_CONST) {
    cfg_copy(cfg, "xs", tr.xs, 8);
  } else if (tr.kind == TRAJ_POSE) {
    cfg_copy(cfg, "xs", tr.xs, 8);
    cfg_copy(cfg, "xt", tr.xt, 8);
    cfg_copy(cfg, "xend", tr.xend, 8);
    cfg_copy(cfg, "xi", tr.xi, 6);
  } else if (tr.kind == TRAJ_LINE || tr.kind == TRAJ_CIRCLE || tr.kind == TRAJ_FIGURE8) {
    cfg_copy(cfg, "q0", tr.q, 4);
    cfg_copy(cfg, "t0", tr.t0, 3);
    if (tr.kind == TRAJ_LINE) {
      cfg_copy(cfg, "u", tr.u, 3);
      cfg_copy(cfg, "ub", tr.ub, 3);
    } else {
      cfg_copy(cfg, "e1", tr.e1, 3);
      cfg_copy(cfg, "e2", tr.e2, 3);
      tr.r = py::cast<double>(cfg["radius"]);
      tr.w0 = py::cast<double>(cfg["w0"]);
      tr.tilt = py::cast<double>(cfg["tilt"]);
    }
  } else {
    throw std::invalid_argument("config traj_kind: not a Cartesian trajectory");
  }
}

// ------------------------------------------------------------------------------------------
// the free rigid body (sim/rigid_body.py simulate, scheme "cg2", no planar mask, every step
// recorded): 2 ẋ = x ∘ ω̂, ω̂̇ = a(t, x, ω̂) the law's output, Crouch–Grossman with Heun's
// tableau, products on the right (body twists), no renormalisation:
//   K1 = a(t, x, w);  W2 = w + h K1;  K2 = a(t + h, x ∘ exp(½h w) ∘ exp(½h w), W2)
//   x ← x ∘ exp(½h w) ∘ exp(½h W2);   w ← w + ½h (K1 + K2)
// Writes rows 0..n_steps (t, x, w, a = K1 or the last a, x_d); returns n_steps + 1, or −(k+1)
// when the state left the finite numbers at step k.
// ------------------------------------------------------------------------------------------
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

class Controller {
 public:
  Controller(const py::bytes& model_bytes, int frame_id, const std::string& osqp_path, const py::dict& cfg)
      : osqp_(osqp_path) {
    robot_ = std::make_unique<RobotTerms>(std::string(model_bytes), frame_id);
    n_ = robot_->nv();
    if (robot_->nq() != n_) throw std::invalid_argument("only arms with nq == nv are supported");
    if (n_ < 1 || n_ > NMAX) throw std::invalid_argument("nv must be in [1, " + std::to_string(NMAX) + "]");
    frame_id_ = frame_id;
    const int n = n_;
    lay_ = std::make_unique<Layout>(n);
    out_.assign(lay_->size, 0.0);

    auto vec = [&](const char* key, int size) {
      auto a = py::cast<std::vector<double>>(cfg[key]);
      if (static_cast<int>(a.size()) != size)
        throw std::invalid_argument(std::string("config ") + key + ": expected " + std::to_string(size));
      return a;
    };
    auto num = [&](const char* key) { return py::cast<double>(cfg[key]); };
    auto ivalue = [&](const char* key) { return py::cast<long>(cfg[key]); };

    // --- QP constants (qp/torque_qp.py TorqueQP.__init__)
    auto tl = vec("tau_limit", n), qh = vec("q_home", n), vl = vec("v_limit", n), al = vec("accel_limit", n);
    auto ql = vec("q_lower", n), qu = vec("q_upper", n), tw = vec("task_weight", 6);
    tau_lim_ = Eigen::Map<Vec>(tl.data(), n);
    q_home_ = Eigen::Map<Vec>(qh.data(), n);
    Vec vlim = Eigen::Map<Vec>(vl.data(), n), alim = Eigen::Map<Vec>(al.data(), n);
    Vec qlo = Eigen::Map<Vec>(ql.data(), n), qup = Eigen::Map<Vec>(qu.data(), n);
    w_posture_ = num("w_posture");
    w_tau_ = num("w_tau");
    posture_kp_ = num("posture_kp");
    posture_kd_ = num("posture_kd");
    dt_ = num("dt");
    const double margin = num("position_margin");
    max_braking_ = num("max_braking");
    damp_ = num("fallback_damping");
    const double braking_fraction = num("braking_fraction");
    unconstrained_first_ = ivalue("unconstrained_first") != 0;
    const double k = 1.0 / dt_;
    for (int i = 0; i < 6; ++i) {
      sw_[i] = std::sqrt(tw[i]);
    }
    unit_w_ = true;
    for (int i = 0; i < 6; ++i) unit_w_ = unit_w_ && tw[i] == 1.0;
    swt_ = std::sqrt(w_tau_);
    G_ = Mat::Zero(6 + 2 * n, n);
    Wv_ = Vec::Zero(6 + 8 * n);
    Vec lim2(2 * n);
    lim2.head(n) = qup.array() - margin;
    lim2.tail(n) = -(qlo.array() + margin);
    lim2 = lim2.cwiseMax(-1e6).cwiseMin(1e6);
    Vec two_ab2(2 * n);
    two_ab2.head(n) = 2.0 * braking_fraction * alim;
    two_ab2.tail(n) = 2.0 * braking_fraction * alim;
    Mat I = Mat::Identity(n, n);
    Mat SI(2 * n, n);
    SI << I, -I;
    S_ = Mat::Zero(7 * n, 2 * n + 1);
    S_.block(n, 0, 2 * n, n) = -(k * k) * SI;
    S_.block(n, 2 * n, 2 * n, 1) = (k * k) * lim2;
    for (int i = 0; i < 2 * n; ++i) {
      const double cq = two_ab2[i] * (k * k);
      S_.block(3 * n + i, 0, 1, n) = -cq * SI.row(i);
      S_.block(3 * n + i, n, 1, n) = -cq * dt_ * SI.row(i);
      S_(3 * n + i, 2 * n) = cq * lim2[i];
    }
    S_.block(5 * n, n, 2 * n, n) = k * SI;
    wp_ = NaN;
    qv1_ = Vec::Zero(2 * n + 1);
    qv1_[2 * n] = 1.0;
    vlimk2_.resize(2 * n);
    vlimk2_ << k * vlim, k * vlim;
    amax_ = alim;
    nbrake2_ = -max_braking_ * alim;  // first half of the Python (2n) array
    act_tol_ = -1e-6 * tau_lim_;
    l_ = Vec::Zero(2 * n);
    u_ = Vec::Zero(2 * n);
    nlo_ = Vec::Zero(n);
    P_ = Mat::Zero(n, n);
    p_ = Vec::Zero(n);
    At_ = Mat::Zero(n, 2 * n);  // Aᵀ: row j = CSC column j of A = [M[:, j]; e_j]
    At_.rightCols(n) = I;
    Ax_.assign(2 * n * n, 0.0);
    Px_.assign(n * (n + 1) / 2, 0.0);
    zeros2n_.assign(2 * n, 0.0);
    last_qdd_ = Vec::Zero(n);
    x_osqp_ = Vec::Zero(n);
    y_osqp_ = Vec::Zero(2 * n);
    xr_ = Vec::Zero(n);
    tau_ = Vec::Zero(n);
    qdd_ = Vec::Zero(n);
    excess_ = Vec::Zero(n);
    Mv_ = Vec::Zero(n);
    M_ = Mat::Zero(n, n);
    h_ = Vec::Zero(n);
    J_ = Mat::Zero(6, n);
    Jp_ = Mat::Zero(6, n);
    Axv_ = Vec::Zero(2 * n);
    side_ = Vec::Zero(2 * n);
    act_.assign(2 * n, 0);

    // --- OSQP set-up (TorqueQP._setup_osqp): dense fixed patterns, placeholder data
    setup_osqp(py::cast<py::dict>(cfg["osqp_settings"]));

    // --- law
    read_law(cfg, law_);

    // --- trajectory
    traj_.kind = static_cast<int>(ivalue("traj_kind"));
    if (traj_.kind == TRAJ_CONST) throw std::invalid_argument("config traj_kind: the controller takes no constant pose");
    traj_.ramp = num("ramp");
    auto copyn = [&](const char* key, double* dst, int size) { cfg_copy(cfg, key, dst, size); };
    auto profile = [&](const std::string& pre, JointProfile& jp) {
      jp.n = n;
      copyn((pre + "q0").c_str(), jp.q0, n);
      copyn((pre + "dq").c_str(), jp.dq, n);
      copyn((pre + "q1").c_str(), jp.q1, n);
      auto sc = vec((pre + "scaling").c_str(), 5);  // V, A, ta, tc, k
      jp.V = sc[0];
      jp.A = sc[1];
      jp.ta = sc[2];
      jp.tc = sc[3];
      jp.k = sc[4];
      jp.still = ivalue((pre + "still").c_str()) != 0;
    };
    if (traj_.kind == TRAJ_JOINT) {
      profile("joint_", traj_.path);
      route_ = std::make_unique<RobotTerms>(std::string(py::cast<py::bytes>(cfg["joint_model"])),
                                            static_cast<int>(ivalue("joint_frame")));
      if (route_->nq() != n || route_->nv() != n) throw std::invalid_argument("joint route model size");
      traj_.fk = route_.get();
      traj_.n_ref = static_cast<int>(ivalue("joint_nref"));
      if (traj_.n_ref < 0) throw std::invalid_argument("joint_nref must be >= 0");
      traj_.xref = vec("joint_xref", 4 * (traj_.n_ref + 1));
    } else {
      read_cartesian_trajectory(cfg, traj_);
    }

    // --- governor (TaskSpaceController)
    max_p_ = num("max_position_error");  // inf: off
    max_r_ = num("max_rotation_error");
    trig_p_ = std::isinf(max_p_) ? INF : 0.9 * max_p_;
    trig_r_ = std::isinf(max_r_) ? INF : 0.9 * max_r_;
    gov_scale_ = num("governed_posture_scale");
    gov_tc_ = num("governor_time_constant");

    // --- posture reference (TaskSpaceController.posture: a JointPath's posture)
    post_on_ = ivalue("posture") != 0;
    if (post_on_) profile("posture_", post_);
    post_q_ = Vec::Zero(n);
    post_v_ = Vec::Zero(n);
    post_a_ = Vec::Zero(n);
    post_delta_ = Vec::Zero(n);

    // --- disturbance observer (MomentumObserver)
    obs_.init(n);
    obs_.on = ivalue("observer") != 0;
    if (obs_.on) {
      obs_.alpha = num("observer_alpha");
      obs_.inv_dt = num("observer_inv_dt");
      obs_.max_ratio = num("observer_max_ratio");
      auto b = vec("observer_bound", n), il = vec("observer_inv_limit", n);
      obs_.bound = Eigen::Map<Vec>(b.data(), n);
      obs_.inv_lim = Eigen::Map<Vec>(il.data(), n);
    }
    reset();
  }

  ~Controller() {
    if (solver_) osqp_.cleanup(solver_);
  }

  int nv() const { return n_; }
  const Layout& layout() const { return *lay_; }
  double* out() { return out_.data(); }

  void reset() {
    have_law_ = false;
    have_prev_ = false;
    g_ = 0.0;
    steps_ = fallbacks_ = solves_ = skipped_ = governed_steps_ = inaccurates_ = 0;
    have_last_qdd_ = false;
    law_.reset();
    obs_.reset();
    osqp_.warm_start(solver_, zeros_n(), zeros2n_.data());
    write_counters();
  }

  // the observer's memory (MomentumObserver.memory / restore): a loop retargeted to a new
  // reference keeps its estimate, so it crosses from one controller to the next
  py::dict observer_memory() const {
    auto arr = [](const Vec& x) { return to_numpy(x.data(), x.size()); };
    py::dict d;
    d["r"] = arr(obs_.r);
    d["estimate"] = arr(obs_.est);
    d["M"] = to_numpy(obs_.M0);
    d["h"] = arr(obs_.h0);
    d["v"] = arr(obs_.v0);
    d["tau"] = arr(obs_.tau);
    d["have_prev"] = obs_.have_prev;
    d["have_tau"] = obs_.have_tau;
    d["max_ratio_seen"] = obs_.seen;
    d["bounded_steps"] = obs_.bounded;
    d["updates"] = obs_.updates;
    return d;
  }

  void set_observer_memory(const py::dict& d) {
    const int n = n_;
    auto get = [&](const char* key, Vec& dst) {
      auto a = py::cast<std::vector<double>>(d[key]);
      if (static_cast<int>(a.size()) != dst.size())
        throw std::invalid_argument(std::string("observer memory ") + key + ": wrong size");
      dst = Eigen::Map<Vec>(a.data(), dst.size());
    };
    get("r", obs_.r);
    get("estimate", obs_.est);
    get("h", obs_.h0);
    get("v", obs_.v0);
    get("tau", obs_.tau);
    auto M = py::cast<std::vector<double>>(d["M"]);  // row-major n × n
    if (static_cast<int>(M.size()) != n * n) throw std::invalid_argument("observer memory M: wrong size");
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) obs_.M0(i, j) = M[i * n + j];
    obs_.have_prev = py::cast<bool>(d["have_prev"]);
    obs_.have_tau = py::cast<bool>(d["have_tau"]);
    obs_.seen = py::cast<double>(d["max_ratio_seen"]);
    obs_.bounded = py::cast<long>(d["bounded_steps"]);
    obs_.updates = py::cast<long>(d["updates"]);
  }

  // The State of robot/model.py at (q, v) into M_, h_, J_, twist, Jdot_qdot and the pose x.
  void compute_state(const double* q, const double* v) { robot_->state(q, v, x_, twist_, jdqd_, J_, M_, h_); }

  // One control step at time t from (q, v): the torque in out()[tau] and the diagnostics.
  int step(double t, const double* q, const double* v) {
    compute_state(q, v);
    if (obs_.on) obs_.compensate(M_, h_, v);  // the QP sees h − τ̂_ext
    const Layout& L = *lay_;
    double* o = out_.data();
    double* os = o + L.scalars;
    // the pose's sign kept continuous (x and −x are the same pose)
    double* x = o + L.x;
    std::memcpy(x, x_, 8 * sizeof(double));
    if (have_prev_ && x[0] * xprev_[0] + x[1] * xprev_[1] + x[2] * xprev_[2] + x[3] * xprev_[3] < 0.0) {
      for (int i = 0; i < 8; ++i) x[i] = -x[i];
    }
    std::memcpy(xprev_, x, 4 * sizeof(double));
    have_prev_ = true;
    std::memcpy(o + L.twist, twist_, 6 * sizeof(double));
    // reference
    double* xd = o + L.x_d;
    double* twd = o + L.twist_d;
    double* dtwd = o + L.dtwist_d;
    traj_.eval(t, xd, twd, dtwd);
    const double* uxd = xd;
    const double* utw = twd;
    const double* udtw = dtwd;
    bool governed = false;
    if (have_law_ && (last_pos_err_ > trig_p_ || last_rot_err_ > trig_r_)) {
      governed = govern(x, xd, o + L.x_gov);
      if (governed) {
        uxd = o + L.x_gov;
        utw = zeros6_;
        udtw = zeros6_;
      }
    }
    const double flag = governed ? 1.0 : 0.0;
    if (g_ != 0.0 || governed) {
      const double tc = gov_tc_;
      g_ += (flag - g_) * (tc == 0.0 ? 1.0 : std::min(1.0, dt_ / tc));
      if (g_ < 1e-6) g_ = 0.0;
    }
    double pos_err, rot_err;
    law_.compute(x, twist_, uxd, utw, udtw, o + L.accel, pos_err, rot_err);
    if (post_on_) {  // TorqueQP.set_posture_reference(*posture(t)): the offset δ
      post_.posture(t, post_q_.data(), post_v_.data(), post_a_.data());
      for (int i = 0; i < n_; ++i) {
        double di = posture_kp_ * (post_q_[i] - q_home_[i]);
        di += posture_kd_ * post_v_[i];
        di += post_a_[i];
        post_delta_[i] = di;
      }
    }
    const double ps = g_ != 0.0 ? 1.0 + (gov_scale_ - 1.0) * g_ : 1.0;
    solve_qp(o + L.accel, ps, q, v);
    if (obs_.on) obs_.applied(o + L.tau);
    last_pos_err_ = pos_err;
    last_rot_err_ = rot_err;
    have_law_ = true;
    ++steps_;
    os[S_POS_ERR] = pos_err;
    os[S_ROT_ERR] = rot_err;
    os[S_GOVERNED] = flag;
    os[S_LAMBDA] = law_.lam;
    os[S_SWITCHES] = static_cast<double>(law_.switches);
    write_counters();
    return static_cast<int>(os[S_STATUS]);
  }

  // the closed-loop simulation (sim/arm.py Simulator.run, exact measurement): ABA of the
  // plant, semi-implicit Euler on the configuration manifold, zero-order hold, saturation
  void set_plant(const py::bytes& model_bytes, const std::vector<double>& tau_limit) {
    plant_ = std::make_unique<RobotTerms>(std::string(model_bytes), frame_id_);
    if (plant_->nv() != n_ || plant_->nq() != n_) throw std::invalid_argument("plant size differs from the controller's");
    if (static_cast<int>(tau_limit.size()) != n_) throw std::invalid_argument("plant tau_limit size");
    plim_ = Eigen::Map<const Vec>(tau_limit.data(), n_);
  }

  // Runs n_steps steps of dt from (q0, v0); logs rows every log_every steps plus the final
  // state into the given arrays. Returns the number of rows written (or −(k+1) when the state
  // left the finite numbers at step k).
  long simulate(const double* q0, const double* v0, long n_steps, double dt, long control_every, long log_every,
                bool reuse_pose, double* L_t, double* L_q, double* L_v, double* L_tau, double* L_x, double* L_xr,
                uint8_t* L_fb, int32_t* L_st, int64_t* L_it, uint8_t* L_cs, double* L_us, int64_t* L_ls,
                uint8_t* L_sat, uint8_t* L_noref, int64_t* L_ost, double* L_qpus) {
    if (!plant_) throw std::runtime_error("no plant model set (set_plant)");
    const int n = n_;
    const Layout& L = *lay_;
    Vec q = Eigen::Map<const Vec>(q0, n), v = Eigen::Map<const Vec>(v0, n), tau = Vec::Zero(n), a(n), qn(n), dv(n);
    bool sat = false, any_res = false;
    long row = 0;
    double* o = out_.data();
    double xk[8], tk[3];
    motion_.reset();
    probe_.reset(record_probe_ ? n_steps / control_every + 1 : 0);
    for (long k = 0; k <= n_steps; ++k) {
      const bool now = k < n_steps && k % control_every == 0;
      double ctrl_us = NaN;
      if (now) {
        const double t = k * dt;
        const auto t0 = std::chrono::steady_clock::now();
        step(t, q.data(), v.data());
        ctrl_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
        if (record_probe_) probe_.record(t, o, L, J_, jdqd_);
        double worst = -INF;
        const double* cmd = o + L.tau;
        for (int i = 0; i < n; ++i) worst = std::max(worst, std::abs(cmd[i]) - plim_[i]);
        bool nonfinite = false;
        for (int i = 0; i < n; ++i) nonfinite = nonfinite || !std::isfinite(cmd[i]);
        if (nonfinite) throw std::runtime_error("the native controller returned a non-finite torque");
        if (worst <= 0.0) {
          tau = Eigen::Map<const Vec>(cmd, n);
          sat = false;
        } else {
          for (int i = 0; i < n; ++i) tau[i] = std::min(std::max(cmd[i], -plim_[i]), plim_[i]);
          sat = true;
        }
        any_res = true;
      }
      // the pose at step k (every step: the path length and swept-volume keyframes)
      if (now && reuse_pose) {
        std::memcpy(xk, o + L.x, 8 * sizeof(double));
      } else {
        plant_->pose(q.data(), xk);
      }
      dq_translation(xk, tk);
      motion_.add(xk, tk);
      if (k % log_every == 0 || k == n_steps) {
        const double t = k * dt;
        std::memcpy(L_x + 8 * row, xk, 8 * sizeof(double));
        if (now) {
          std::memcpy(L_xr + 8 * row, o + L.x_d, 8 * sizeof(double));
        } else {
          double tw[6], dtw[6];
          traj_.eval(t, L_xr + 8 * row, tw, dtw);
        }
        L_noref[row] = 0;
        L_t[row] = t;
        std::memcpy(L_q + n * row, q.data(), n * sizeof(double));
        std::memcpy(L_v + n * row, v.data(), n * sizeof(double));
        std::memcpy(L_tau + n * row, tau.data(), n * sizeof(double));
        if (any_res) {
          const double* os = o + L.scalars;
          L_fb[row] = os[S_FALLBACK] != 0.0;
          L_st[row] = static_cast<int32_t>(os[S_STATUS]);
          L_ost[row] = static_cast<int64_t>(os[S_OSQP_STATUS]);
          L_it[row] = static_cast<int64_t>(os[S_ITERATIONS]);
        } else {
          L_fb[row] = 0;
          L_st[row] = -1;
          L_ost[row] = 0;
          L_it[row] = 0;
        }
        L_sat[row] = sat;
        L_ls[row] = law_.switches;
        L_cs[row] = now;
        L_us[row] = ctrl_us;
        L_qpus[row] = now ? o[L.scalars + S_SOLVE_TIME] * 1e6 : NaN;
        ++row;
        if (k == n_steps) break;
      }
      plant_->aba(q.data(), v.data(), tau.data(), a.data());
      v += dt * a;
      dv = dt * v;
      plant_->integrate(q.data(), dv.data(), qn.data());
      q = qn;
      if (!std::isfinite(v.sum())) return -(k + 1);  // left the finite numbers at t = (k + 1) dt
    }
    motion_.finish();
    return row;
  }

  // the last simulate's full-rate motion (motion.hpp) and its keyframe rule
  const MotionTrack& motion() const { return motion_; }
  // the last simulate's per-control-step probe (jobs/compare.py _StepProbe), recorded only
  // when asked (25 bytes a control step); a step called from Python clears it
  const StepProbe& probe() const { return probe_; }
  void set_record_probe(bool on) { record_probe_ = on; }
  void clear_probe() { probe_.reset(0); }
  void set_motion_steps(double step_m, double step_rad) { motion_.set_steps(step_m, step_rad); }

  py::tuple state_py(py::array_t<double, py::array::c_style | py::array::forcecast> q,
                     py::array_t<double, py::array::c_style | py::array::forcecast> v) {
    check_qv(q, v);
    compute_state(q.data(), v.data());
    return py::make_tuple(to_numpy(x_, 8), to_numpy(twist_, 6), to_numpy(J_), to_numpy(jdqd_, 6), to_numpy(M_),
                          to_numpy(h_.data(), n_));
  }

  void check_qv(const py::array_t<double, py::array::c_style | py::array::forcecast>& q,
                const py::array_t<double, py::array::c_style | py::array::forcecast>& v) const {
    if (q.ndim() != 1 || q.shape(0) != n_ || v.ndim() != 1 || v.shape(0) != n_)
      throw std::invalid_argument("q and v must have shape (" + std::to_string(n_) + ",)");
  }

 private:
  const double* zeros_n() const { return zeros2n_.data(); }

  void write_counters() {
    double* os = out_.data() + lay_->scalars;
    os[S_STEPS] = static_cast<double>(steps_);
    os[S_FALLBACKS] = static_cast<double>(fallbacks_);
    os[S_SOLVES] = static_cast<double>(solves_);
    os[S_SKIPPED] = static_cast<double>(skipped_);
    os[S_GOVERNED_STEPS] = static_cast<double>(governed_steps_);
    os[S_GOV_FILTER] = g_;
    os[S_INACCURATES] = static_cast<double>(inaccurates_);
  }

  void setup_osqp(const py::dict& st) {
    const int n = n_;
    OSQPSettings s;
    osqp_.set_default_settings(&s);
    for (auto item : st) {
      const std::string key = py::cast<std::string>(item.first);
      const py::handle val = item.second;
      auto i = [&]() { return static_cast<OSQPInt>(py::cast<long>(val)); };
      auto f = [&]() { return py::cast<double>(val); };
      if (key == "device") s.device = i();
      else if (key == "linsys_solver") s.linsys_solver = static_cast<osqp_linsys_solver_type>(i());
      else if (key == "verbose") s.verbose = i();
      else if (key == "warm_starting") s.warm_starting = i();
      else if (key == "scaling") s.scaling = i();
      else if (key == "polishing") s.polishing = i();
      else if (key == "rho") s.rho = f();
      else if (key == "rho_is_vec") s.rho_is_vec = i();
      else if (key == "sigma") s.sigma = f();
      else if (key == "alpha") s.alpha = f();
      else if (key == "cg_max_iter") s.cg_max_iter = i();
      else if (key == "cg_tol_reduction") s.cg_tol_reduction = i();
      else if (key == "cg_tol_fraction") s.cg_tol_fraction = f();
      else if (key == "cg_precond") s.cg_precond = static_cast<osqp_precond_type>(i());
      else if (key == "adaptive_rho") s.adaptive_rho = i();
      else if (key == "adaptive_rho_interval") s.adaptive_rho_interval = i();
      else if (key == "adaptive_rho_fraction") s.adaptive_rho_fraction = f();
      else if (key == "adaptive_rho_tolerance") s.adaptive_rho_tolerance = f();
      else if (key == "max_iter") s.max_iter = i();
      else if (key == "eps_abs") s.eps_abs = f();
      else if (key == "eps_rel") s.eps_rel = f();
      else if (key == "eps_prim_inf") s.eps_prim_inf = f();
      else if (key == "eps_dual_inf") s.eps_dual_inf = f();
      else if (key == "scaled_termination") s.scaled_termination = i();
      else if (key == "check_termination") s.check_termination = i();
      else if (key == "check_dualgap") s.check_dualgap = i();
      else if (key == "time_limit") s.time_limit = f();
      else if (key == "delta") s.delta = f();
      else if (key == "polish_refine_iter") s.polish_refine_iter = i();
      else throw std::invalid_argument("unknown OSQP setting " + key);
    }
    // P: upper triangle, column j holds rows 0..j; A = [M; I], all 2n² entries
    std::vector<OSQPInt> Pp(n + 1), Pi, Ap(n + 1), Ai;
    std::vector<OSQPFloat> Pxv, Axv;
    for (int j = 0; j < n; ++j) {
      Pp[j] = static_cast<OSQPInt>(Pi.size());
      for (int i = 0; i <= j; ++i) {
        Pi.push_back(i);
        Pxv.push_back(1.0);
      }
      Ap[j] = static_cast<OSQPInt>(Ai.size());
      for (int i = 0; i < 2 * n; ++i) {
        Ai.push_back(i);
        Axv.push_back(1.0);
      }
    }
    Pp[n] = static_cast<OSQPInt>(Pi.size());
    Ap[n] = static_cast<OSQPInt>(Ai.size());
    OSQPCscMatrix P{n, n, Pp.data(), Pi.data(), Pxv.data(), Pp[n], -1, 0};
    OSQPCscMatrix A{2 * n, n, Ap.data(), Ai.data(), Axv.data(), Ap[n], -1, 0};
    std::vector<double> q0(n, 0.0), l0(2 * n, -1.0), u0(2 * n, 1.0);
    OSQPInt err = osqp_.setup(&solver_, &P, q0.data(), &A, l0.data(), u0.data(), 2 * n, n, &s);
    if (err) throw std::runtime_error("osqp_setup failed with code " + std::to_string(err));
  }

  // the reference governor (controller.py _govern): true when it saturates
  bool govern(const double* x, const double* xd_in, double* xg) {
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
    if (!std::isinf(max_p_) && et > max_p_) s = std::min(s, max_p_ / et);
    if (!std::isinf(max_r_) && er > max_r_) s = std::min(s, max_r_ / er);
    if (s >= 1.0) return false;
    ++governed_steps_;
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

  // ---------------------------------------------------------------- the torque QP
  void set_posture(double wp) {
    const int n = n_;
    const double swp = std::sqrt(wp);
    S_.topRows(n).setZero();
    for (int i = 0; i < n; ++i) {
      S_(i, i) = swp * posture_kp_;
      S_(i, n + i) = swp * posture_kd_;
      S_(i, 2 * n) = -swp * posture_kp_ * q_home_[i];
    }
    G_.bottomRows(n).setZero();
    for (int i = 0; i < n; ++i) G_(6 + n + i, i) = swp;
    wp_ = wp;
  }

  // P, p and the bound terms of the work vector; false when an input is not finite
  bool qp_data(const double* accel, double posture_scale, const double* q, const double* v) {
    const int n = n_;
    const double wp = w_posture_ * posture_scale;
    if (wp != wp_) set_posture(wp);
    for (int i = 0; i < n; ++i) {
      qv1_[i] = q[i];
      qv1_[n + i] = v[i];
    }
    Wv_.segment(6 + n, 7 * n).noalias() = S_ * qv1_;
    if (post_on_) {  // the posture reference: q̈_post += δ
      const double swp = std::sqrt(wp);
      for (int i = 0; i < n; ++i) Wv_[6 + n + i] -= swp * post_delta_[i];
    }
    for (int i = 0; i < 6; ++i) Wv_[i] = jdqd_[i] - accel[i];
    Wv_.segment(6, n) = h_ * swt_;
    G_.block(6, 0, n, n) = M_ * swt_;
    if (unit_w_) {
      G_.topRows(6) = J_;
    } else {
      for (int i = 0; i < 6; ++i) {
        Wv_[i] *= sw_[i];
        G_.row(i) = J_.row(i) * sw_[i];
      }
    }
    const double chk = G_.squaredNorm() + Wv_.squaredNorm();
    P_.noalias() = G_.transpose() * G_;
    p_.noalias() = G_.transpose() * Wv_.head(6 + 2 * n);
    return std::isfinite(chk);
  }

  // TorqueQP._accel_bounds: q̈_hi into u_[n:], −q̈_lo into nlo_
  void accel_bounds() {
    const int n = n_;
    double* bc = Wv_.data() + 6 + 2 * n;  // B' (2n), C' (2n)
    for (int i = 0; i < 4 * n; ++i) bc[i] = std::max(bc[i], 0.0);
    double* d = bc + 2 * n;
    const double* V = Wv_.data() + 6 + 6 * n;
    for (int i = 0; i < 2 * n; ++i) {
      double di = std::sqrt(d[i]);
      di = std::min(di, vlimk2_[i]);
      di = std::min(di, bc[i]);
      d[i] = di - V[i];
    }
    double mn = INF;
    for (int i = 0; i < n; ++i) {
      u_[n + i] = std::min(d[i], amax_[i]);
      nlo_[i] = std::min(d[n + i], amax_[i]);
      mn = std::min(mn, u_[n + i] + nlo_[i]);
    }
    if (mn < 0.0) {
      for (int i = 0; i < n; ++i) {
        if (u_[n + i] + nlo_[i] < 0.0) {
          const double cap = -nbrake2_[i];
          const double h_ = std::min(std::max(d[i], -cap), cap);
          nlo_[i] = std::max(std::min(std::max(d[n + i], -cap), cap), 0.025 * cap - h_);
          u_[n + i] = h_;
        }
      }
    }
  }

  // Cholesky solve P x = b (LAPACK dposv): false when P is not positive definite
  template <typename MatT, typename VecT>
  bool dposv(const MatT& A, const VecT& b, Vec& x) {
    llt_.compute(A);
    if (llt_.info() != Eigen::Success) return false;
    x = llt_.solve(b);
    return true;
  }

  void result(const Vec& tau, const Vec& qdd, int status, int osqp_status, long iters, double dt_s, bool fallback,
              const Vec& excess_or_tau, bool excess_mode, bool have_side = false) {
    const Layout& L = *lay_;
    double* o = out_.data();
    const int n = n_;
    for (int i = 0; i < n; ++i) {
      o[L.tau + i] = tau[i];
      o[L.qdd + i] = qdd[i];
      if (excess_mode) o[L.active + i] = excess_or_tau[i] >= act_tol_[i] ? 1.0 : 0.0;
      else o[L.active + i] = std::abs(tau[i]) >= tau_lim_[i] * (1 - 1e-6) ? 1.0 : 0.0;
    }
    double* os = o + L.scalars;
    os[S_STATUS] = status;
    os[S_OSQP_STATUS] = osqp_status;
    os[S_ITERATIONS] = static_cast<double>(iters);
    os[S_SOLVE_TIME] = dt_s;
    os[S_FALLBACK] = fallback ? 1.0 : 0.0;
    // QPResult.active_constraints: the blocks of the refined active set with a nonzero row
    bool at = false, aj = false;
    if (have_side) {
      for (int i = 0; i < n; ++i) {
        at = at || side_[i] != 0.0;
        aj = aj || side_[n + i] != 0.0;
      }
    }
    os[S_ACTIVE_TORQUE] = at ? 1.0 : 0.0;
    os[S_ACTIVE_JOINT] = aj ? 1.0 : 0.0;
  }

  // TorqueQP._unconstrained: the closed form if feasible
  bool unconstrained(long iters, double dt_s) {
    const int n = n_;
    if (!dposv(P_, -p_, xr_)) return false;
    tau_.noalias() = M_ * xr_;
    tau_ += h_;
    double emax = -INF, hmax = -INF, lmin = INF;
    for (int i = 0; i < n; ++i) {
      excess_[i] = std::abs(tau_[i]) - tau_lim_[i];
      emax = std::max(emax, excess_[i]);
      hmax = std::max(hmax, xr_[i] - u_[n + i]);
      lmin = std::min(lmin, xr_[i] + nlo_[i]);
    }
    if (emax <= 0.0 && hmax <= FEAS_TOL && lmin >= -FEAS_TOL) {
      result(tau_, xr_, ST_SOLVED, 0, iters, dt_s, false, excess_, true);
      return true;
    }
    return false;
  }

  // max over rows of max(l − A x, A x − u)
  double violation(const Vec& xr) {
    Axv_.noalias() = At_.transpose() * xr;
    double w = -INF;
    for (int i = 0; i < 2 * n_; ++i) w = std::max(w, std::max(l_[i] - Axv_[i], Axv_[i] - u_[i]));
    return w;
  }

  // torque_qp._active_guess: OSQP's active set from its multipliers into side_
  void active_guess(const Vec& y) {
    const int m2 = 2 * n_;
    double aymax = 0.0;
    for (int i = 0; i < m2; ++i) aymax = std::max(aymax, std::abs(y[i]));
    const double thr = 1e-9 * std::max(1.0, aymax);
    for (int i = 0; i < m2; ++i) {
      const double s = y[i] > 0.0 ? 1.0 : (y[i] < 0.0 ? -1.0 : (std::isnan(y[i]) ? NaN : 0.0));
      side_[i] = std::abs(y[i]) <= thr ? 0.0 : s;
    }
  }

  // TorqueQP._refine: exact solution on OSQP's active set; true with xr_ when accepted
  bool refine(const Vec& y) {
    const int n = n_;
    const int m2 = 2 * n;
    if (y.squaredNorm() <= 1e-24) {
      if (dposv(P_, -p_, xr_) && violation(xr_) <= FEAS_TOL) {
        side_.setZero();  // no active row
        return true;
      }
    }
    active_guess(y);
    for (int it = 0; it < REFINE_ITERS; ++it) {
      int m = 0;
      for (int i = 0; i < m2; ++i)
        if (side_[i] != 0.0) act_[m++] = i;
      if (m > n) return false;
      bool have_nu = false;
      int worst_nu_i = -1;
      double nu_min = INF, nu_absmax = 0.0;
      if (m == 0) {
        if (!dposv(P_, -p_, xr_)) return false;
      } else {
        K_.resize(n + m, n + m);
        K_.topLeftCorner(n, n) = P_;
        rhs_.resize(n + m);
        rhs_.head(n) = -p_;
        for (int c = 0; c < m; ++c) {
          const int r = act_[c];
          for (int j = 0; j < n; ++j) {
            K_(j, n + c) = At_(j, r);
            K_(n + c, j) = At_(j, r);
          }
          rhs_[n + c] = side_[r] > 0 ? u_[r] : l_[r];
        }
        K_.bottomRightCorner(m, m).setZero();
        lu_.compute(K_);
        // LAPACK dgesv reports an exactly singular U
        const auto& LU = lu_.matrixLU();
        for (int i = 0; i < n + m; ++i)
          if (LU(i, i) == 0.0) return false;
        sol_ = lu_.solve(rhs_);
        xr_ = sol_.head(n);
        have_nu = true;
        for (int c = 0; c < m; ++c) {
          const double nu = sol_[n + c] * side_[act_[c]];
          if (nu < nu_min) {
            nu_min = nu;
            worst_nu_i = c;
          }
          nu_absmax = std::max(nu_absmax, std::abs(nu));
        }
      }
      Axv_.noalias() = At_.transpose() * xr_;
      double wmax = -INF;
      int wi = 0;
      for (int i = 0; i < m2; ++i) {  // np.argmax: the first largest
        const double w = std::max(l_[i] - Axv_[i], Axv_[i] - u_[i]);
        if (i == 0 || w > wmax) {
          wmax = w;
          wi = i;
        }
      }
      if (have_nu && nu_min < -1e-9 * (1.0 + nu_absmax)) {
        side_[act_[worst_nu_i]] = 0.0;
      } else if (wmax > FEAS_TOL) {
        const double hi_v = Axv_[wi] - u_[wi], lo_v = l_[wi] - Axv_[wi];
        side_[wi] = hi_v > lo_v ? 1.0 : -1.0;
      } else {
        return true;
      }
    }
    return false;
  }

  // TorqueQP._finish
  void finish(const Vec& qdd_in, int status, long iters, double dt_s, int osqp_status, bool have_side) {
    const int n = n_;
    qdd_ = qdd_in;
    tau_.noalias() = M_ * qdd_;
    tau_ += h_;
    double worst = -INF, rel = -INF;
    bool nan = false;
    for (int i = 0; i < n; ++i) {
      excess_[i] = std::abs(tau_[i]) - tau_lim_[i];
      if (std::isnan(excess_[i])) nan = true;
      worst = std::max(worst, excess_[i]);
      rel = std::max(rel, excess_[i] / tau_lim_[i]);
    }
    if (nan) worst = NaN;
    if (!(worst <= 0.0)) {
      if (!std::isfinite(worst) || rel > TAU_VIOLATION_TOL) {
        fallback(status == ST_SOLVED       ? ST_FB_TORQUE_SOLVED
                 : status == ST_SOLVED_REFINED ? ST_FB_TORQUE_REFINED
                                           : ST_FB_TORQUE_INACCURATE,
                 osqp_status, iters, dt_s);
        return;
      }
      for (int i = 0; i < n; ++i) tau_[i] = std::min(std::max(tau_[i], -tau_lim_[i]), tau_lim_[i]);
      dposv(M_, tau_ - h_, qdd_);
    }
    result(tau_, qdd_, status, osqp_status, iters, dt_s, false, excess_, true, have_side);
  }

  // TorqueQP._fallback: the safe torque clip(h − c M v)
  void fallback(int status, int osqp_status, long iters, double dt_s) {
    const int n = n_;
    ++fallbacks_;
    Eigen::Map<const Vec> vm(v_now_, n);
    Mv_.noalias() = M_ * vm;
    tau_ = h_ - damp_ * Mv_;
    if (!tau_.allFinite()) {
      robot_->gravity(q_now_, tau_);
    }
    for (int i = 0; i < n; ++i) tau_[i] = std::min(std::max(tau_[i], -tau_lim_[i]), tau_lim_[i]);
    if (!tau_.allFinite()) tau_.setZero();
    lu_n_.compute(M_);
    bool singular = false;
    for (int i = 0; i < n; ++i)
      if (lu_n_.matrixLU()(i, i) == 0.0 || !std::isfinite(lu_n_.matrixLU()(i, i))) singular = true;
    if (singular) qdd_.setConstant(NaN);
    else qdd_ = lu_n_.solve(tau_ - h_);
    osqp_.warm_start(solver_, zeros_n(), zeros2n_.data());
    result(tau_, qdd_, status, osqp_status, iters, dt_s, true, tau_, false);
  }

  // TorqueQP.solve (solver "osqp")
  void solve_qp(const double* accel, double posture_scale, const double* q, const double* v) {
    const int n = n_;
    ++solves_;
    q_now_ = q;
    v_now_ = v;
    const bool ok = qp_data(accel, posture_scale, q, v);
    if (!ok) {
      fallback(ST_FB_NONFINITE, 0, 0, 0.0);
      return;
    }
    accel_bounds();
    if (unconstrained_first_) {
      if (unconstrained(0, 0.0)) {
        ++skipped_;
        last_qdd_ = xr_;
        have_last_qdd_ = true;
        return;
      }
    }
    int c = 0;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i <= j; ++i) Px_[c++] = P_(i, j);
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        At_(j, i) = M_(j, i);
        Ax_[j * 2 * n + i] = M_(j, i);
      }
      for (int i = 0; i < n; ++i) Ax_[j * 2 * n + n + i] = (i == j) ? 1.0 : 0.0;
    }
    for (int i = 0; i < n; ++i) {
      l_[n + i] = -nlo_[i];
      l_[i] = -tau_lim_[i] - h_[i];
      u_[i] = tau_lim_[i] - h_[i];
    }
    const auto t0 = std::chrono::steady_clock::now();
    if (have_last_qdd_) {
      osqp_.warm_start(solver_, last_qdd_.data(), zeros2n_.data());
      have_last_qdd_ = false;
    }
    osqp_.update_data_vec(solver_, p_.data(), l_.data(), u_.data());
    osqp_.update_data_mat(solver_, Px_.data(), nullptr, static_cast<OSQPInt>(Px_.size()), Ax_.data(), nullptr,
                          static_cast<OSQPInt>(Ax_.size()));
    osqp_.solve(solver_);
    const double dt_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const int sv = static_cast<int>(solver_->info->status_val);
    const long iters = static_cast<long>(solver_->info->iter);
    x_osqp_ = Eigen::Map<const Vec>(solver_->solution->x, n);
    y_osqp_ = Eigen::Map<const Vec>(solver_->solution->y, 2 * n);
    if (sv == OSQP_SOLVED) {
      if (y_osqp_.squaredNorm() <= 1e-24) {
        if (unconstrained(iters, dt_s)) return;
      }
      if (refine(y_osqp_)) {
        finish(xr_, ST_SOLVED, iters, dt_s, sv, true);
      } else {  // OSQP's answer, unverified: status "inaccurate", active set from y
        active_guess(y_osqp_);
        const long fb = fallbacks_;
        finish(x_osqp_, ST_INACCURATE, iters, dt_s, sv, true);
        if (fallbacks_ == fb) ++inaccurates_;
      }
      return;
    }
    if (sv == OSQP_SOLVED_INACCURATE || sv == OSQP_MAX_ITER_REACHED) {
      if (refine(y_osqp_)) {
        finish(xr_, ST_SOLVED_REFINED, iters, dt_s, sv, true);
        return;
      }
    }
    fallback(ST_FB_OSQP, sv, iters, dt_s);
  }

  // ---------------------------------------------------------------- members
  OsqpApi osqp_;
  OSQPSolver* solver_ = nullptr;
  std::unique_ptr<RobotTerms> robot_, plant_;
  Vec plim_;
  MotionTrack motion_;
  int frame_id_ = 0;
  int n_ = 0;
  std::unique_ptr<Layout> lay_;
  std::vector<double> out_;
  // state
  double x_[8] = {}, twist_[6] = {}, jdqd_[6] = {};
  Mat M_, J_, Jp_;
  StepProbe probe_;
  bool record_probe_ = false;
  Vec h_;
  // controller memory
  bool have_prev_ = false, have_law_ = false;
  double xprev_[4] = {};
  double last_pos_err_ = 0.0, last_rot_err_ = 0.0;
  double g_ = 0.0;
  double max_p_ = INF, max_r_ = INF, trig_p_ = INF, trig_r_ = INF, gov_scale_ = 100.0, gov_tc_ = 0.1;
  long steps_ = 0, fallbacks_ = 0, solves_ = 0, skipped_ = 0, governed_steps_ = 0, inaccurates_ = 0;
  const double zeros6_[6] = {0, 0, 0, 0, 0, 0};
  Law law_;
  Trajectory traj_;
  std::unique_ptr<RobotTerms> route_;  // the joint route's arm (its FK is the reference)
  JointProfile post_;                  // the posture reference's path
  bool post_on_ = false;
  Vec post_q_, post_v_, post_a_, post_delta_;
  Observer obs_;
  // QP
  Vec tau_lim_, q_home_, act_tol_, vlimk2_, amax_, nbrake2_;
  double w_posture_ = 0, w_tau_ = 0, posture_kp_ = 0, posture_kd_ = 0, dt_ = 1e-3, max_braking_ = 4, damp_ = 10;
  double sw_[6] = {}, swt_ = 0, wp_ = NaN;
  bool unit_w_ = true, unconstrained_first_ = false, have_last_qdd_ = false;
  Mat G_, S_, P_, At_;
  Vec Wv_, qv1_, p_, l_, u_, nlo_, last_qdd_, x_osqp_, y_osqp_, xr_, tau_, qdd_, excess_, Mv_, Axv_, side_;
  std::vector<int> act_;
  std::vector<double> Ax_, Px_, zeros2n_;
  Eigen::LLT<Mat> llt_;
  KMat K_;
  KVec rhs_, sol_;
  Eigen::PartialPivLU<KMat> lu_;
  Eigen::PartialPivLU<NMat> lu_n_;
  const double* q_now_ = nullptr;
  const double* v_now_ = nullptr;
};

}  // namespace dqt

using dqt::Controller;
using Arr = py::array_t<double, py::array::c_style | py::array::forcecast>;

template <typename T>
T* ptr(py::array& a, const char* name, long rows, long cols) {
  if (!a.dtype().is(py::dtype::of<T>()) || !(a.flags() & py::array::c_style) || !a.writeable())
    throw std::invalid_argument(std::string("log array ") + name + ": wrong dtype or not C-contiguous/writeable");
  if (a.size() != rows * cols) throw std::invalid_argument(std::string("log array ") + name + ": wrong size");
  return static_cast<T*>(a.mutable_data());
}

PYBIND11_MODULE(_core, m) {
  m.doc() = "dq-taskspace compiled control step and closed-loop simulation (see core.cpp)";
  m.attr("NMAX") = dqt::NMAX;
  m.attr("BUILD_PIN_VERSION") = DQ_BUILD_PIN_VERSION;
  m.attr("BUILD_OSQP_VERSION") = DQ_BUILD_OSQP_VERSION;
  m.def(
      "rigid_simulate",
      [](const py::dict& cfg, const Arr& x0, const Arr& w0, long n_steps, double dt, py::dict logs) {
        if (x0.ndim() != 1 || x0.shape(0) != 8 || w0.ndim() != 1 || w0.shape(0) != 6)
          throw std::invalid_argument("x0 must have shape (8,) and twist0 (6,)");
        if (n_steps < 0) throw std::invalid_argument("n_steps must be >= 0");
        dqt::Law law;
        dqt::read_law(cfg, law);
        dqt::Trajectory traj;
        dqt::read_cartesian_trajectory(cfg, traj);
        const long rows = n_steps + 1;
        auto A = [&](const char* k) { return py::cast<py::array>(logs[k]); };
        py::array t = A("t"), x = A("x"), w = A("twist"), a = A("accel"), xr = A("x_ref");
        double *pt = ptr<double>(t, "t", rows, 1), *px = ptr<double>(x, "x", rows, 8),
               *pw = ptr<double>(w, "twist", rows, 6), *pa = ptr<double>(a, "accel", rows, 6),
               *pxr = ptr<double>(xr, "x_ref", rows, 8);
        std::vector<double> xa(x0.data(), x0.data() + 8), wa(w0.data(), w0.data() + 6);
        long r;
        {
          py::gil_scoped_release release;  // no Python object is touched below
          r = dqt::rigid_simulate(law, traj, xa.data(), wa.data(), n_steps, dt, pt, px, pw, pa, pxr);
        }
        return py::make_tuple(r, law.switches);
      },
      py::arg("config"), py::arg("x0"), py::arg("twist0"), py::arg("n_steps"), py::arg("dt"), py::arg("logs"),
      "The free rigid body under a law (sim/rigid_body.py simulate, cg2): (rows or -(k+1), λ switches).");
  py::class_<Controller>(m, "Controller")
      .def(py::init<const py::bytes&, int, const std::string&, const py::dict&>(), py::arg("model"),
           py::arg("frame_id"), py::arg("osqp_library"), py::arg("config"))
      .def_property_readonly("nv", &Controller::nv)
      .def_property_readonly(
          "layout",
          [](const Controller& c) {
            const auto& L = c.layout();
            py::dict d;
            d["tau"] = L.tau;
            d["qdd"] = L.qdd;
            d["accel"] = L.accel;
            d["x"] = L.x;
            d["x_d"] = L.x_d;
            d["twist_d"] = L.twist_d;
            d["dtwist_d"] = L.dtwist_d;
            d["x_gov"] = L.x_gov;
            d["active"] = L.active;
            d["twist"] = L.twist;
            d["scalars"] = L.scalars;
            d["size"] = L.size;
            return d;
          })
      .def_property_readonly(
          "out",
          [](py::object self) {
            Controller& c = self.cast<Controller&>();
            return py::array_t<double>({c.layout().size}, {sizeof(double)}, c.out(), self);
          })
      .def(
          "step",
          [](Controller& c, double t, const Arr& q, const Arr& v) {
            c.check_qv(q, v);
            c.clear_probe();  // a Python loop over the native step: no probe of it
            return c.step(t, q.data(), v.data());
          },
          py::arg("t"), py::arg("q"), py::arg("v"))
      .def("reset", &Controller::reset)
      .def("observer_memory", &Controller::observer_memory)
      .def("set_observer_memory", &Controller::set_observer_memory, py::arg("memory"))
      .def("state", &Controller::state_py, py::arg("q"), py::arg("v"))
      .def("set_plant", &Controller::set_plant, py::arg("model"), py::arg("tau_limit"))
      .def("set_record_probe", &Controller::set_record_probe, py::arg("on"))
      .def("set_motion_steps", &Controller::set_motion_steps, py::arg("step_m"), py::arg("step_rad"))
      .def("motion",
           [](const Controller& c) {  // (path length [m], (K, 8) keyframes) of the last simulate
             const auto& mt = c.motion();
             const long k = static_cast<long>(mt.keys.size() / 8);
             py::array_t<double> keys({k, 8L});
             if (k) std::memcpy(keys.mutable_data(), mt.keys.data(), mt.keys.size() * sizeof(double));
             return py::make_tuple(mt.path, keys);
           })
      .def("probe",
           [](const Controller& c) {  // (t, active, |a*|, |a − a*|) per control step of the last simulate
             const auto& p = c.probe();
             py::array_t<double> t(p.n), dem(p.n), miss(p.n);
             py::array_t<bool> act(p.n);
             for (long i = 0; i < p.n; ++i) {
               t.mutable_data()[i] = p.t[i];
               dem.mutable_data()[i] = p.demand[i];
               miss.mutable_data()[i] = p.miss[i];
               act.mutable_data()[i] = p.active[i] != 0;
             }
             return py::make_tuple(t, act, dem, miss);
           })
      .def(
          "simulate",
          [](Controller& c, const Arr& q0, const Arr& v0, long n_steps, double dt, long control_every, long log_every,
             bool reuse_pose, py::dict logs) {
            c.check_qv(q0, v0);
            const long n = c.nv();
            const long rows = py::cast<py::array>(logs["t"]).size();
            auto A = [&](const char* k) { return py::cast<py::array>(logs[k]); };
            py::array t = A("t"), q = A("q"), v = A("v"), tau = A("tau"), x = A("x"), xr = A("x_ref"), fb = A("fb"),
                      st = A("status"), it = A("iterations"), cs = A("control_step"), us = A("control_us"),
                      ls = A("lambda_switches"), sat = A("saturated"), noref = A("noref"), ost = A("osqp_status");
            double *pt = ptr<double>(t, "t", rows, 1), *pq = ptr<double>(q, "q", rows, n),
                   *pv = ptr<double>(v, "v", rows, n), *ptau = ptr<double>(tau, "tau", rows, n),
                   *px = ptr<double>(x, "x", rows, 8), *pxr = ptr<double>(xr, "x_ref", rows, 8),
                   *pus = ptr<double>(us, "control_us", rows, 1);
            uint8_t *pfb = ptr<uint8_t>(fb, "fb", rows, 1), *pcs = ptr<uint8_t>(cs, "control_step", rows, 1),
                    *psat = ptr<uint8_t>(sat, "saturated", rows, 1), *pno = ptr<uint8_t>(noref, "noref", rows, 1);
            int32_t* pst = ptr<int32_t>(st, "status", rows, 1);
            int64_t *pit = ptr<int64_t>(it, "iterations", rows, 1), *pls = ptr<int64_t>(ls, "lambda_switches", rows, 1),
                    *post = ptr<int64_t>(ost, "osqp_status", rows, 1);
            py::array qpus = A("qp_solve_us");
            double* pqpus = ptr<double>(qpus, "qp_solve_us", rows, 1);
            if (n_steps < 0 || control_every < 1 || log_every < 1)
              throw std::invalid_argument("simulate: n_steps must be >= 0, control_every and log_every >= 1");
            const long need = n_steps / log_every + 1 + (n_steps % log_every ? 1 : 0);
            if (rows < need) throw std::invalid_argument("log arrays too short");
            std::vector<double> qa(q0.data(), q0.data() + n), va(v0.data(), v0.data() + n);
            py::gil_scoped_release release;  // no Python object is touched below
            return c.simulate(qa.data(), va.data(), n_steps, dt, control_every, log_every, reuse_pose, pt, pq, pv,
                              ptau, px, pxr, pfb, pst, pit, pcs, pus, pls, psat, pno, post, pqpus);
          },
          py::arg("q0"), py::arg("v0"), py::arg("n_steps"), py::arg("dt"), py::arg("control_every"),
          py::arg("log_every"), py::arg("reuse_pose"), py::arg("logs"));
}
