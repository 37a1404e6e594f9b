// The compiled control step (control/controller.py TaskSpaceController.step), one call per step:
//   State     RobotTerms::state (robot/robot.hpp): M, h, LOCAL J, body twist, J̇q̇, pose x;
//   sign      the pose's sign kept continuous along the run;
//   observer  the disturbance observer's bounded estimate taken off h (control/observer.hpp);
//   reference the trajectory kind at t (trajectories/trajectory.hpp, joint_route.hpp);
//   governor  the reference governor and its posture-weight filter (control/governor.hpp);
//   law       the task-space law's a* (laws/law.hpp);
//   QP        the torque QP under its constraint objects (qp/torque_qp.hpp).
// Frames and orders: DESIGN.md §3 (quaternions [w, x, y, z], x = q + ε ½ t ∘ q, 6-vectors
// [angular; linear]). Every formula is a transcription of the Python module named beside it, in
// the same order of operations where that is cheap (tests/unit/test_native.py). The outputs go
// to one block of doubles (common.hpp Layout) that Python reads as a numpy view.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common.hpp"
#include "control/governor.hpp"
#include "control/observer.hpp"
#include "laws/law.hpp"
#include "qp/torque_qp.hpp"
#include "trajectories/trajectory.hpp"

namespace dqt {

class RobotTerms;

// a JointPath's time scaling and end points as the config gives them (sizes checked: n each,
// scaling = V, A, ta, tc, k)
struct ProfileConfig {
  std::vector<double> q0, dq, q1, scaling;
  bool still = true;
};

// everything the Controller is built from (bindings/config.cpp fills it from native/__init__.py's
// dict); sizes are checked against the model's nv
struct ControllerConfig {
  QPConfig qp;
  Law law;
  Trajectory traj;            // a Cartesian kind, filled; or TRAJ_JOINT with the fields below
  ProfileConfig joint_path;   // TRAJ_JOINT: the route's path,
  std::string joint_model;    // its arm (Model::saveToString),
  int joint_frame = 0;        // frame,
  std::vector<double> joint_xref;  // and sign references (4 (n_ref + 1))
  double max_position_error = INF, max_rotation_error = INF, governed_posture_scale = 100.0;
  double governor_time_constant = 0.1;
  bool posture = false;       // the posture reference (a JointPath's posture)
  ProfileConfig posture_path;
  bool observer = false;
  double observer_alpha = 0.0, observer_inv_dt = 0.0, observer_max_ratio = 1.0;
  std::vector<double> observer_bound, observer_inv_limit;
  bool friction = false;      // the known joint friction (control/friction.py), added to h
  std::vector<double> friction_coulomb, friction_viscous;
  double friction_inv_smoothing = 0.0;
};

class Controller {
 public:
  Controller(const std::string& model_text, int frame_id, const std::string& osqp_path, const ControllerConfig& cfg);
  ~Controller();

  int nv() const { return n_; }
  int frame_id() const { return frame_id_; }
  const Layout& layout() const { return *lay_; }
  double* out() { return out_.data(); }
  const double* out() const { return out_.data(); }

  // everything carried between steps back to its initial value
  void reset();
  // the torque the arm holds before the next step (TorqueQP::hold)
  void hold_torque(const double* tau) { qp_->hold(tau); }
  // The State of robot/model.py at (q, v) into M, h, J, twist, J̇q̇ and the pose x.
  void compute_state(const double* q, const double* v);
  // One control step at time t [s] from (q, v): the torque in out()[tau] and the diagnostics;
  // returns the status code (enum Status).
  int step(double t, const double* q, const double* v);
  // bench (issue 22 item 2): at (t, q, v), interleaved on the step's own Pinocchio data, the
  // wall time [ns] of the Pinocchio calls the step makes alone (ns[0]), of the step (ns[1]; the
  // two in alternating order from call to call), of computeAllTerms + frame calls, Robot.state's
  // (ns[2]), and of forwardKinematics(q, v, 0) + crba + nonLinearEffects + frame calls (ns[3]);
  // the step's outputs as step()'s (the State's data is then the last variant's)
  void bench_step(double t, const double* q, const double* v, long* ns);
  // the reference at t (the trajectory's eval)
  void reference(double t, double* x8, double* tw, double* dtw) const { traj_.eval(t, x8, tw, dtw); }

  // the last State
  const double* pose() const { return x_; }
  const double* twist() const { return twist_; }
  const double* jdqd() const { return jdqd_; }
  const Mat& J() const { return J_; }
  const Mat& M() const { return M_; }
  const Vec& h() const { return h_; }
  long lambda_switches() const { return law_.switches; }
  // the last step's QP
  const TorqueQP& qp() const { return *qp_; }
  // the observer's memory (MomentumObserver.memory / restore)
  Observer& observer() { return obs_; }
  const Observer& observer() const { return obs_; }

 private:
  void set_reference(const ControllerConfig& cfg);
  void set_observer(const ControllerConfig& cfg);
  void write_counters();

  std::unique_ptr<RobotTerms> robot_;
  int frame_id_ = 0;
  int n_ = 0;
  std::unique_ptr<Layout> lay_;
  std::vector<double> out_;
  std::unique_ptr<TorqueQP> qp_;
  // state
  double x_[8] = {}, twist_[6] = {}, jdqd_[6] = {};
  Mat M_, J_;
  Vec h_;
  // controller memory
  bool have_prev_ = false, have_law_ = false;
  double xprev_[4] = {};
  double last_pos_err_ = 0.0, last_rot_err_ = 0.0;
  double dt_ = 1e-3, posture_kp_ = 0, posture_kd_ = 0;
  Vec q_home_;
  long steps_ = 0;
  long bench_calls_ = 0;  // bench_step calls (the order of its floor and step alternates)
  const double zeros6_[6] = {0, 0, 0, 0, 0, 0};
  Governor gov_;
  Law law_;
  Trajectory traj_;
  std::unique_ptr<RobotTerms> route_;  // the joint route's arm (its FK is the reference)
  JointProfile post_;                  // the posture reference's path
  bool post_on_ = false;
  Vec post_q_, post_v_, post_a_, post_delta_;
  Observer obs_;
  bool fric_on_ = false;
  Vec fric_c_, fric_v_;  // Coulomb level [N·m], viscous coefficient [N·m·s/rad]
  double fric_inv_s_ = 0.0;  // 1 / smoothing speed [s/rad]
};

}  // namespace dqt
