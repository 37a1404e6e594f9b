// The torque limits' rows (torque_limits.hpp).
#include "qp/constraints/torque_limits.hpp"

namespace dqt {

bool TorqueLimits::update(const QPState& s, Eigen::Ref<Mat>, double* l, double* u) {
  const Eigen::Index n = lim_.size();  // Aᵀ = Mᵀ = M: the TorqueQP's (ROWS_MASS)
  for (Eigen::Index i = 0; i < n; ++i) {
    l[i] = -lim_[i] - s.h[i];
    u[i] = lim_[i] - s.h[i];
  }
  return true;
}

}  // namespace dqt
