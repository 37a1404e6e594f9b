// The joint route's path and its reference (joint_route.hpp).
#include "trajectories/joint_route.hpp"

#include <cmath>

#include "robot/robot.hpp"

namespace dqt {

// _profile: (s, ṡ, s̈) at t [s], s held at 0 before and 1 after the motion
void JointProfile::profile(double t, double& s, double& sd, double& sdd) const {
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
void JointProfile::posture(double t, double* q, double* v, double* a) const {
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

void joint_path_eval(const JointProfile& path, RobotTerms& fk, const std::vector<double>& xref, int n_ref, double t,
                     double* x8, double* tw, double* dtw) {
  double qj[NMAX], vj[NMAX], aj[NMAX];
  path.posture(t, qj, vj, aj);
  fk.motion(qj, vj, aj, x8, tw, dtw);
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
}

}  // namespace dqt
