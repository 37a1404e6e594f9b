// The Pinocchio side of the compiled step (robot.cpp): one arm model and its data, behind a
// narrow interface so that the rest of the extension compiles without Pinocchio's headers.
//
// Conventions (robot/model.py, DESIGN.md §3): the pose is the unit dual quaternion of
// T_base_ee with q_w >= 0, twists and Jacobian rows are [angular; linear] (Pinocchio's
// [linear; angular] swapped here), the body twist and J̇q̇ are LOCAL, M is symmetric.
//
// It also holds the two plain-double pose helpers both sides use (inline): the dual quaternion
// of a rotation and a translation, and the rotation matrix of a unit quaternion.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

namespace dqt {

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

class RobotTerms {
 public:
  // model_text: pinocchio::Model::saveToString() (Python: model.saveToString())
  RobotTerms(const std::string& model_text, int frame_id);
  ~RobotTerms();
  RobotTerms(const RobotTerms&) = delete;
  RobotTerms& operator=(const RobotTerms&) = delete;

  int nq() const;
  int nv() const;

  // computeAllTerms + updateFramePlacement + LOCAL frame Jacobian, velocity, acceleration
  void state(const double* q, const double* v, double* x8, double* twist6, double* jdqd6, Eigen::MatrixXd& J,
             Eigen::MatrixXd& M, Eigen::VectorXd& h);
  // generalised gravity g(q) (own data)
  void gravity(const double* q, Eigen::VectorXd& g);
  // forward kinematics only: the EE pose at q
  void pose(const double* q, double* x8);
  // q̈ = ABA(q, v, τ)
  void aba(const double* q, const double* v, const double* tau, double* a);
  // forward kinematics to second order (own data): the EE pose at q, the LOCAL frame
  // velocity [ω; v] and the LOCAL spatial frame acceleration [ω̇; a] for (q, q̇, q̈)
  // (reference/joint_route.py JointPath.__call__)
  void motion(const double* q, const double* v, const double* a, double* x8, double* twist6, double* dtwist6);
  // q ⊕ dv on the configuration manifold
  void integrate(const double* q, const double* dv, double* q_out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dqt
