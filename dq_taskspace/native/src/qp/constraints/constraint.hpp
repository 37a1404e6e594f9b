// A constraint of the torque QP (qp/constraints/base.py): rows over the joint accelerations,
//   l ≤ A q̈ ≤ u   (rows() rows, A: rows() × n),
// rebuilt every control step from the State. The TorqueQP stacks its constraints in order (the
// torque limits, then the joint limits, then any added ones) into OSQP's A = [A_1; A_2; ...] and
// the exact active-set refinement sees every row.
//
// A new constraint kind: one file qp/constraints/<name>.{hpp,cpp} with a class derived from
// Constraint, added to the list in TorqueQP's constructor (qp/torque_qp.cpp), and its scalar slot
// (common.hpp enum Scalar, S_ACTIVE_*) for the "active" report.
#pragma once

#include <algorithm>

#include "common.hpp"

namespace dqt {

// what a constraint's rows may read at this step
struct QPState {
  const Mat& M;     // mass matrix (n × n) [kg m²]
  const Vec& h;     // nonlinear effects, less the observer's estimate [N·m]
  const Mat& J;     // LOCAL frame Jacobian [ω; v] (6 × n)
  const double* q;  // joint positions [rad] (n)
  const double* v;  // joint velocities [rad/s] (n)
  // the torque commanded at the previous control step [N·m] (n; torque_rate.hpp), or null
  const double* tau_prev = nullptr;
};

// what A of a constraint's rows is: its own (update() writes Aᵀ), the step's mass matrix M
// (torque-type rows, τ = M q̈ + h) or the identity (box rows on q̈). For the last two, update()
// writes l and u alone and the TorqueQP writes Aᵀ (M, or I once at construction) only when a
// solve needs it. The closed form's check tests the ROWS_IDENTITY rows q̈ ≤ u itself (to
// FEAS_TOL) and the ROWS_MASS rows by their tau_feasible() on its torque, before their update():
// the TorqueQP makes the torque-type rows only on a step that needs a solve
enum RowsKind { ROWS_OWN = 0, ROWS_MASS = 1, ROWS_IDENTITY = 2 };

class Constraint {
 public:
  virtual ~Constraint() = default;
  virtual int rows() const = 0;
  virtual int rows_kind() const { return ROWS_OWN; }
  // the scalar slot (enum Scalar) set when one of these rows is in the refined active set
  virtual int active_scalar() const = 0;
  // this step's rows: Aᵀ into At (n × rows(); column r = row r of A; not for ROWS_MASS and
  // ROWS_IDENTITY), l and u (rows() each); false when an input is not finite (the QP then falls
  // back)
  virtual bool update(const QPState& s, Eigen::Ref<Mat> At, double* l, double* u) = 0;
  // whether q̈ = x meets this step's rows (the QP's closed-form shortcut, checked before OSQP;
  // called for ROWS_OWN only); by default max over rows of max(l − A x, A x − u) ≤ FEAS_TOL
  // ROWS_MASS only: whether the torque τ = M q̈ + h (n) [N·m] meets this step's rows to
  // FEAS_TOL, from their bounds on τ (the rows l ≤ M q̈ ≤ u less h); false too when an input is
  // not finite. By default false: the step then goes to the solvers, which see the rows
  virtual bool tau_feasible(const QPState&, const double*) const { return false; }
  virtual bool feasible(const Vec& x, const Eigen::Ref<const Mat>& At, const double* l, const double* u) const {
    for (Eigen::Index r = 0; r < At.cols(); ++r) {
      const double ax = At.col(r).dot(x);
      if (!(std::max(l[r] - ax, ax - u[r]) <= FEAS_TOL)) return false;
    }
    return true;
  }
};

}  // namespace dqt
