// The torque limits (qp/constraints/torque.py): |τ| ≤ τ_max with τ = M q̈ + h, as rows over q̈:
//   −τ_max − h ≤ M q̈ ≤ τ_max − h.
#pragma once

#include "qp/constraints/constraint.hpp"

namespace dqt {

class TorqueLimits : public Constraint {
 public:
  explicit TorqueLimits(const Vec& tau_limit) : lim_(tau_limit) {}
  int rows() const override { return static_cast<int>(lim_.size()); }
  int rows_kind() const override { return ROWS_MASS; }  // A = M
  int active_scalar() const override { return S_ACTIVE_TORQUE; }
  bool update(const QPState& s, Eigen::Ref<Mat> At, double* l, double* u) override;
  // no tau_feasible: the TorqueQP's closed form tests |τ| ≤ τ_max itself, without tolerance
  // (TorqueQP::unconstrained_n), for the TorqueLimits it builds first from the same limits

 private:
  Vec lim_;  // τ_max [N·m]
};

}  // namespace dqt
