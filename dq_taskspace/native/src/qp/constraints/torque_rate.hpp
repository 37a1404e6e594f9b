// The torque rate (qp/constraints/torque_rate.py): |τ − τ_prev| ≤ τ̇_max Δt per joint, with
// τ = M q̈ + h and τ_prev the torque the QP commanded at the previous control step (at the first
// step after construction or reset: the gravity torque g(q) of that step's posture, the torque
// an arm at rest already holds), as rows over q̈:
//   τ_prev − τ̇_max Δt − h ≤ M q̈ ≤ τ_prev + τ̇_max Δt − h.
// τ̇_max is the robot TOML's [qp] torque_rate_limit [N·m/s] (the Panda's 1,000 N·m/s,
// libfranka's kMaxTorqueRate); Δt the control period.
#pragma once

#include "qp/constraints/constraint.hpp"

namespace dqt {

class TorqueRate : public Constraint {
 public:
  // rate [N·m/s] (n), dt the control period [s]
  TorqueRate(const Vec& rate, double dt) : step_(rate * dt) {}
  int rows() const override { return static_cast<int>(step_.size()); }
  int rows_kind() const override { return ROWS_MASS; }  // A = M
  int active_scalar() const override { return S_ACTIVE_TORQUE_RATE; }
  bool update(const QPState& s, Eigen::Ref<Mat> At, double* l, double* u) override;
  bool tau_feasible(const QPState& s, const double* tau) const override;  // |τ − τ_prev| ≤ τ̇_max Δt
  // the largest torque change of one control period, τ̇_max Δt [N·m] (n)
  const Vec& step() const { return step_; }

 private:
  Vec step_;
};

}  // namespace dqt
