// The joint route's path (trajectories/joint_route.py JointPath): q(t) = q₀ + s(t) Δq, all joints
// on one time scaling s (half-sine acceleration phases, cruise, mirrored deceleration), and the
// reference it gives: the forward kinematics of that path (pose, LOCAL twist and its derivative),
// the pose's sign taken from a table of references along the path.
#pragma once

#include <vector>

#include "common.hpp"

namespace dqt {

class RobotTerms;

struct JointProfile {
  int n = 0;
  bool still = true;                              // no motion (duration 0): the goal, at rest
  double V = 1.0, A = 1.0, ta = 0.0, tc = 0.0, k = 1.0;  // _Scaling
  double q0[NMAX] = {}, dq[NMAX] = {}, q1[NMAX] = {};   // start, goal − start, goal [rad]

  // JointPath.duration [s]
  double duration() const { return still ? 0.0 : (2.0 * ta + tc) / k; }

  // _profile: (s, ṡ, s̈) at t [s], s held at 0 before and 1 after the motion
  void profile(double t, double& s, double& sd, double& sdd) const;
  // JointPath.posture: (q, q̇, q̈) [rad, rad/s, rad/s²] at t
  void posture(double t, double* q, double* v, double* a) const;
};

// JointPath.__call__: the reference at t [s] of the path through the arm's kinematics fk, its
// sign continuous with xref (n_ref + 1 quaternions along the path, 4 each)
void joint_path_eval(const JointProfile& path, RobotTerms& fk, const std::vector<double>& xref, int n_ref, double t,
                     double* x8, double* tw, double* dtw);

}  // namespace dqt
