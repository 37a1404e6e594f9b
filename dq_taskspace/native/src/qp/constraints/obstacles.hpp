// Obstacle avoidance rows of the torque QP (qp/constraints/obstacles.py ObstacleAvoidance) and
// the signed distance of a sphere to the obstacle shapes (geometry/shapes.py), base frame.
//
// Per (sphere i, obstacle j), row j k + i of the block, with d = d_j(p_i, r_i), n = ∂d/∂p,
// H = ∂²d/∂p² of the shape and the sphere kinematics p̈_i = J_i q̈ + b_i (robot/collision.hpp):
//
//   d̈ + k_d ḋ + k_p (d − margin) ≥ 0   ⇔   (nᵀ J_i) q̈ ≥ −nᵀ b_i − ṗᵀ H ṗ − k_d ḋ − k_p (d − margin)
//
// upper bound +∞; a pair farther than `activation` beyond its margin keeps a zero row with lower
// bound −∞. Infinite bounds are handed to OSQP as ±1e30 (the Python QP's _rows_ok does the
// same for rows it does not trust). Shapes, as shapes.py (same formulas, same order):
//   plane  d = n·(p − p₀) − r,                 H = 0
//   sphere d = ‖p − c‖ − R − r, n = (p − c)/‖p − c‖, H = (I − n nᵀ)/‖p − c‖ (‖p − c‖ < 1e-12: n = +z, H = 0)
//   box    outside: d = ‖e‖ − r, e from the nearest point, H = (P − n nᵀ)/‖e‖ (P the beyond axes);
//          inside: d = −(distance to the nearest face) − r, n its normal, H = 0
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common.hpp"
#include "qp/constraints/constraint.hpp"
#include "robot/collision.hpp"

namespace dqt {

enum ShapeKind { SHAPE_PLANE = 0, SHAPE_SPHERE = 1, SHAPE_BOX = 2 };

struct Shape {
  int kind = SHAPE_PLANE;
  double a[3] = {};     // plane: a point on it; sphere, box: the centre [m]
  double b[3] = {};     // plane: the unit normal toward the free side; box: the full size [m]
  double radius = 0.0;  // sphere: its radius [m]
  double margin = 0.0;  // the clearance kept [m]
};

struct Distance {
  double d = 0.0;     // signed distance, surface to surface [m]
  double n[3] = {};   // ∂d/∂p, unit
  double H[9] = {};   // ∂²d/∂p² row-major [1/m]
  bool flat = true;   // H = 0
};

// shapes.py Shape.distance of the sphere (centre p, radius r)
void shape_distance(const Shape& s, const double* p, double r, Distance& out);

// what the core needs of an ObstacleAvoidance (obstacles.py native_config)
struct ObstacleConfig {
  std::string model;           // the SphereSet's model copy (model.saveToString())
  std::vector<int> frames;     // its sphere frames
  std::vector<double> radius;  // (k,) [m]
  std::vector<Shape> shapes;
  double kp = 100.0, kd = 20.0, activation = 0.3;
};

class ObstacleAvoidance : public Constraint {
 public:
  explicit ObstacleAvoidance(const ObstacleConfig& cfg);
  int rows() const override { return k_ * static_cast<int>(shapes_.size()); }
  int active_scalar() const override { return S_ACTIVE_OBSTACLES; }
  int nv() const { return nv_; }
  // the rows at (q, v) into At (nv × rows(): At(j, r) = A[r, j]), l and u; false when a row is
  // not usable (A not finite, a NaN or +∞ lower bound: the QP's "bad_constraint_rows")
  bool update(const QPState& s, Eigen::Ref<Mat> At, double* l, double* u) override;

 private:
  std::unique_ptr<SphereKinematics> kin_;
  int k_ = 0, nv_ = 0;
  std::vector<double> radius_;
  std::vector<Shape> shapes_;
  double kp_ = 100.0, kd_ = 20.0, activation_ = 0.3;
  std::vector<double> p_, pd_, J_, b_;
};

}  // namespace dqt
