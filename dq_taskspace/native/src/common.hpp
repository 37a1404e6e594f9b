// What every file of the compiled core shares (issue 19: the C++ tree mirrors the package):
// the capacity NMAX, the Eigen types, ±∞ and NaN. Nothing here includes pybind11 or Pinocchio.
//
// Layout of native/src (one file per piece of the Python package):
//   geometry/dualquat.hpp      plain-double quaternion / dual-quaternion algebra (inline)
//   robot/                     every Pinocchio call (the only folder that includes Pinocchio):
//                              the arm (robot.*), its collision spheres (collision.*)
//   trajectories/              trajectory kinds (trajectory.*), the joint route (joint_route.*),
//                              a scenario's segmented reference (segments.*)
//   laws/                      error terms and the law dispatch (law.*), one file per law
//   control/                   observer, governor, the controller (one control step)
//   qp/                        the OSQP C API (osqp_api.*), the torque QP (torque_qp.*, its cost problem.cpp) and its
//                              constraint objects (qp/constraints/: rows over q̈; torque and
//                              joint limits, obstacles, torque rate)
//   sim/                       the closed loop (closed_loop.*), the rigid body (rigid_body.*),
//                              the full-rate motion (motion.hpp), the step probe (probe.hpp)
//   bindings/                  pybind11 only: module.cpp and one expose-*.cpp per topic
//   analysis/sweep.cpp         the separate _sweep module
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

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

// DQT_AVX2 marks the second copy of a kernel: the same body (an always-inline template) compiled
// once for the baseline x86-64 (SSE2) and once for AVX2 (4-lane vectors), the copy chosen at run
// time by have_avx2(): the CPU has AVX2 and DQ_TASKSPACE_NO_AVX2 is unset, empty or "0" (read
// once). No FMA (and -ffp-contract=off, setup.py, whatever CFLAGS bring)
// and no reassociation in either copy: lane by lane the same operations, so the same results,
// bit for bit (tests/unit/test_native_kernels.py). Elsewhere than x86-64 the copies are one.
#if defined(__GNUC__) && defined(__x86_64__)
#define DQT_AVX2 __attribute__((target("avx2")))
inline bool have_avx2() {
  static const bool yes = [] {
    const char* no = std::getenv("DQ_TASKSPACE_NO_AVX2");
    return __builtin_cpu_supports("avx2") && !(no && *no && std::strcmp(no, "0") != 0);
  }();
  return yes;
}
#else
#define DQT_AVX2
inline bool have_avx2() { return false; }
#endif

// constants of qp/torque_qp.py
constexpr double TAU_VIOLATION_TOL = 1e-3;
constexpr int REFINE_ITERS = 8;
constexpr double FEAS_TOL = 1e-8;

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
    scalars = o; o += 21;
    size = o;
  }
};
// indices inside the scalar block
enum Scalar {
  S_STATUS = 0, S_OSQP_STATUS, S_ITERATIONS, S_SOLVE_TIME, S_FALLBACK, S_POS_ERR, S_ROT_ERR, S_GOVERNED,
  S_LAMBDA, S_SWITCHES, S_STEPS, S_FALLBACKS, S_SOLVES, S_SKIPPED, S_GOVERNED_STEPS, S_GOV_FILTER,
  S_ACTIVE_TORQUE, S_ACTIVE_JOINT,  // the refined active set has torque / joint-limit rows
  S_INACCURATES,                    // steps returned with status "inaccurate"
  S_ACTIVE_OBSTACLES,               // ... has obstacle rows (qp/constraints/obstacles.hpp)
  S_ACTIVE_TORQUE_RATE              // ... has torque-rate rows (qp/constraints/torque_rate.hpp)
};
// status codes (Python maps them to QPResult.status strings)
enum Status {
  ST_SOLVED = 0, ST_SOLVED_REFINED = 1, ST_FB_NONFINITE = 2, ST_FB_TORQUE_SOLVED = 3,
  ST_FB_TORQUE_REFINED = 4, ST_FB_OSQP = 5,  // + OSQP status value in S_OSQP_STATUS
  ST_INACCURATE = 6, ST_FB_TORQUE_INACCURATE = 7,
  ST_FB_BAD_ROWS = 8  // a constraint's rows not usable with finite data (torque_qp.py _rows_ok)
};

}  // namespace dqt
