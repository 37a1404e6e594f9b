// The Cartesian references (trajectories/trajectory.py): a pose held or reached by a minimum-jerk
// screw (pose), a line, a circle and a figure eight (planar), each time-warped by a minimum-jerk
// speed ramp; the joint route's path (joint_route.hpp, kind TRAJ_JOINT) and a constant pose
// (rigid_body.constant_reference). eval gives the reference pose x_d (8), its LOCAL body twist
// [ω; v] (6) [rad/s, m/s] and the twist's derivative (6) [rad/s², m/s²] at t [s].
//
// A new trajectory kind: a TrajKind value and one branch in Trajectory::eval (trajectory.cpp)
// with its own file; or, for a reference with state of its own (trajectories/segments.cpp), a
// ReferenceSource installed as Trajectory::source with kind TRAJ_SOURCE.
#pragma once

#include <memory>
#include <vector>

#include "common.hpp"
#include "trajectories/joint_route.hpp"

namespace dqt {

class RobotTerms;

enum TrajKind {
  TRAJ_POSE = 0, TRAJ_LINE = 1, TRAJ_CIRCLE = 2, TRAJ_FIGURE8 = 3, TRAJ_JOINT = 4, TRAJ_CONST = 5,
  TRAJ_SOURCE = 6  // a ReferenceSource (the extension point)
};

// A reference kind that lives in a file of its own: the same outputs as Trajectory::eval.
class ReferenceSource {
 public:
  virtual ~ReferenceSource() = default;
  virtual void eval(double t, double* x8, double* tw, double* dtw) = 0;
  virtual void reset() {}
};

struct Trajectory {
  int kind = TRAJ_POSE;
  double ramp = 0.0;
  double xs[8] = {}, xt[8] = {}, xend[8] = {}, xi[6] = {};           // pose
  double q[4] = {}, t0[3] = {}, u[3] = {}, ub[3] = {};               // line (q, t0 also planar)
  double e1[3] = {}, e2[3] = {}, r = 0.0, w0 = 0.0, tilt = 0.0;      // planar
  double stop = INF;  // planar with cycles: ramped out over the last `ramp`, at rest after stop
  JointProfile path;                                                 // joint: the path,
  RobotTerms* fk = nullptr;                                          // its arm's kinematics,
  std::vector<double> xref;                                          // sign references (4 each)
  int n_ref = 0;

  std::shared_ptr<ReferenceSource> source;                           // TRAJ_SOURCE

  // _warp: time warp g with speed ramped 0 -> 1 (minimum jerk) over ramp
  static void warp(double t, double ramp, double& g, double& gd, double& gdd);
  // _Planar._time: warp ramped in; with a stop, ramped out (mirror image) and constant after it
  void time(double t, double& g, double& gd, double& gdd) const;

  void eval(double t, double* x8, double* tw, double* dtw) const;

 private:
  void eval_pose(double t, double* x8, double* tw, double* dtw) const;
  void eval_line(double g, double gd, double gdd, double* x8, double* tw, double* dtw) const;
  void eval_planar(double g, double gd, double gdd, double* x8, double* tw, double* dtw) const;
  [[gnu::always_inline]] inline void planar(double g, double gd, double gdd, double* x8, double* tw,
                                            double* dtw) const;  // eval_planar's body
  DQT_AVX2 void planar_avx2(double g, double gd, double gdd, double* x8, double* tw, double* dtw) const;
};

}  // namespace dqt
