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

}  // namespace dqt
