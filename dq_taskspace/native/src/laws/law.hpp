// The task-space laws (laws/dq.py, se3.py, geodesic.py, decoupled.py): the error terms of one
// pose (laws/_kernel.py error_terms) and the dispatch to one file per law:
//   laws/dq.cpp (λ hysteresis, corrected or paper sign), laws/se3.cpp, laws/geodesic.cpp,
//   laws/decoupled.cpp.
// Each law maps the error terms and its gains to the desired body-twist derivative
// a* = [ω̇; v̇] (6, LOCAL) [rad/s², m/s²].
// A new law: a LawKind value, one file laws/<name>.cpp with its function declared below, one
// branch in Law::compute (law.cpp), its config in bindings/config.cpp.
#pragma once

namespace dqt {

enum LawKind { LAW_DQ = 0, LAW_SE3 = 1, LAW_GEODESIC = 2, LAW_DECOUPLED = 3 };

// laws/_kernel.py error_terms: the 31 error quantities of one pose
struct ErrorTerms {
  double qw, qx, qy, qz, p0, p1, p2, we0, we1, we2, ve0, ve1, ve2, u0, u1, u2, u3, u4, u5, Ww0, Ww1, Ww2;
  double r00, r01, r02, r10, r11, r12, r20, r21, r22;
};

// the error terms of pose x (twist tw) against the reference xd (twd, dtwd)
ErrorTerms error_terms(const double* x, const double* tw, const double* xd, const double* twd, const double* dtwd);

// one law each (its own file); acc: the desired body-twist derivative (6)
// (dq_accel's half: the rotation error's half angle atan2(|q_v|, |q_w|) [rad] of its logarithm)
void dq_accel(const ErrorTerms& e, const double* kp, const double* kd, double delta, bool paper_sign, int& lam,
              long& switches, double* acc, double* half);
void se3_accel(const ErrorTerms& e, const double* kp, const double* kd, double* acc);
void geodesic_accel(const ErrorTerms& e, const double* x, const double* tw, const double* twd, const double* dtwd,
                    const double* kp, const double* kd, bool iso, double* acc);
void decoupled_accel(const ErrorTerms& e, const double* kp, const double* kd, double* acc);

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
               double* acc, double& pos_err, double& rot_err);
};

}  // namespace dqt
