// The robot's collision spheres (robot/collision.py SphereSet.kinematics): centres, velocities,
// point Jacobians and drift accelerations in the base frame, from Pinocchio's frame algorithms
// on the model copy that carries one operational frame per sphere centre.
//
// At (q, v), LOCAL_WORLD_ALIGNED (the centre's motion, base-frame axes):
//   p_i = oMf_i.translation,  ṗ_i = J_i v  (J_i the linear rows of the LWA frame Jacobian),
//   p̈_i = J_i q̈ + b_i,  b_i the classical acceleration of the centre at q̈ = 0.
// The same calls in the same order as the Python (computeJointJacobians, forwardKinematics
// (q, v, 0), then per sphere updateFramePlacement, getFrameJacobian, getFrameVelocity,
// getFrameClassicalAcceleration), so both give the same numbers to round-off.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common.hpp"

namespace dqt {

class SphereKinematics {
 public:
  // model_text: the SphereSet's model copy (model.saveToString()); frame_ids: its sphere frames
  SphereKinematics(const std::string& model_text, const std::vector<int>& frame_ids);
  ~SphereKinematics();
  SphereKinematics(const SphereKinematics&) = delete;
  SphereKinematics& operator=(const SphereKinematics&) = delete;

  int count() const;
  int nv() const;
  // p, pdot, b: (k, 3) row-major [m, m/s, m/s²]; J: k blocks of (3, nv), row-major [m/rad]
  void compute(const double* q, const double* v, double* p, double* pdot, double* J, double* b);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dqt
