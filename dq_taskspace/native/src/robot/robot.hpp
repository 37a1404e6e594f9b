// The Pinocchio side of the compiled step (robot.cpp): one arm model and its data, behind a
// narrow interface so that the rest of the extension compiles without Pinocchio's headers.
//
// Conventions (robot/model.py, DESIGN.md §3): the pose is the unit dual quaternion of
// T_base_ee with q_w >= 0, twists and Jacobian rows are [angular; linear] (Pinocchio's
// [linear; angular] swapped here), the body twist and J̇q̇ are LOCAL, M is symmetric.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

namespace dqt {

class RobotTerms {
 public:
  // model_text: pinocchio::Model::saveToString() (Python: model.saveToString())
  RobotTerms(const std::string& model_text, int frame_id);
  ~RobotTerms();
  RobotTerms(const RobotTerms&) = delete;
  RobotTerms& operator=(const RobotTerms&) = delete;

  int nq() const;
  int nv() const;

  // the State (robot/model.py Robot.state, which calls computeAllTerms) with the fewest calls
  // that give the same M, h, J and J̇q̇ (to 1e-12, tests/unit/test_native.py): crba (WORLD
  // convention: oMi and the joint Jacobians too) + nonLinearEffects (v, and the accelerations of
  // q̈ = 0 less gravity, from which the EE joint's is restored), then updateFramePlacement and the
  // LOCAL frame Jacobian, velocity and acceleration (the acceleration of a zero q̈: J̇q̇)
  void state(const double* q, const double* v, double* x8, double* twist6, double* jdqd6, Eigen::MatrixXd& J,
             Eigen::MatrixXd& M, Eigen::VectorXd& h);
  // The Pinocchio calls alone, on state()'s own data (the step's cache), for timing them:
  // STATE_CALLS the calls state() makes, COMPUTE_ALL_TERMS computeAllTerms + updateFramePlacement
  // + frame Jacobian, velocity, acceleration (what Robot.state calls in Python), FK_CRBA_NLE
  // forwardKinematics(q, v, 0) + crba + nonLinearEffects + the same frame calls
  enum Calls { STATE_CALLS = 0, COMPUTE_ALL_TERMS = 1, FK_CRBA_NLE = 2 };
  void pinocchio_calls(const double* q, const double* v, int which);
  // generalised gravity g(q) (own data)
  void gravity(const double* q, Eigen::VectorXd& g);
  // forward kinematics only: the EE pose at q
  void pose(const double* q, double* x8);
  // q̈ = ABA(q, v, τ)
  void aba(const double* q, const double* v, const double* tau, double* a);
  // forward kinematics to second order (own data): the EE pose at q, the LOCAL frame
  // velocity [ω; v] and the LOCAL spatial frame acceleration [ω̇; a] for (q, q̇, q̈)
  // (trajectories/joint_route.py JointPath.__call__)
  void motion(const double* q, const double* v, const double* a, double* x8, double* twist6, double* dtwist6);
  // q ⊕ dv on the configuration manifold
  void integrate(const double* q, const double* dv, double* q_out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dqt
