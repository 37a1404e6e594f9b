// The torque-rate rows (torque_rate.hpp).
#include "qp/constraints/torque_rate.hpp"

namespace dqt {

bool TorqueRate::update(const QPState& s, Eigen::Ref<Mat>, double* l, double* u) {
  if (!s.tau_prev) return false;
  const Eigen::Index n = step_.size();  // Aᵀ = Mᵀ = M: the TorqueQP's (ROWS_MASS)
  for (Eigen::Index i = 0; i < n; ++i) {
    const double tp = s.tau_prev[i];
    if (!std::isfinite(tp)) return false;
    l[i] = tp - step_[i] - s.h[i];
    u[i] = tp + step_[i] - s.h[i];
  }
  return true;
}

bool TorqueRate::tau_feasible(const QPState& s, const double* tau) const {
  if (!s.tau_prev) return false;
  const Eigen::Index n = step_.size();
  for (Eigen::Index i = 0; i < n; ++i) {
    const double tp = s.tau_prev[i];  // a NaN or ∞ here fails the test (and update())
    if (!(std::max(tp - step_[i] - tau[i], tau[i] - (tp + step_[i])) <= FEAS_TOL)) return false;
  }
  return true;
}

}  // namespace dqt
