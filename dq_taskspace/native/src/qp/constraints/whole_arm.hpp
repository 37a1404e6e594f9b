// Whole-arm and self-collision rows of the torque QP (qp/constraints/whole_arm.py
// WholeArmAvoidance): one row per pair of robot/geometry.hpp, the second-order vector-field
// inequality on the pair's signed distance d (convex hulls, coal), on two points per pair:
// row k on coal's witness points, row P + k (P pairs) on the look-ahead vertex when one predicts
// less than the witness (robot/geometry.hpp; else a zero row):
//
//   d̈ + k_d ḋ + k_p (d − margin) ≥ 0
//   ⇔  n·(J_b − J_a) q̈ ≥ −n·(b_b − b_a) − k_d ḋ − k_p (d − margin)
//
// upper bound +∞. A pair whose bounding spheres are already farther than its activation
// distance beyond its margin (obstacle pairs: `activation`, self pairs: `self_activation`), or
// whose exact distance is, keeps a zero row with lower bound −∞ (±1e30 for OSQP), so the QP's
// sparsity pattern is fixed.
#pragma once

#include <memory>
#include <vector>

#include "common.hpp"
#include "qp/constraints/constraint.hpp"
#include "robot/geometry.hpp"

namespace dqt {

class WholeArmAvoidance : public Constraint {
 public:
  explicit WholeArmAvoidance(const WholeArmConfig& cfg);
  int rows() const override { return 2 * geom_->pairs(); }
  int active_scalar() const override { return S_ACTIVE_OBSTACLES; }
  int nv() const { return geom_->nv(); }
  bool update(const QPState& s, Eigen::Ref<Mat> At, double* l, double* u) override;

 private:
  std::unique_ptr<ArmGeometry> geom_;
  std::vector<double> margin_, act_;
  double kp_, kd_;
  std::vector<double> row_, look_;
};

}  // namespace dqt
