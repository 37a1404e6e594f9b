// The joint limits' rows (joint_limits.hpp).
#include "qp/constraints/joint_limits.hpp"

#include <algorithm>
#include <cmath>

namespace dqt {

JointLimits::JointLimits(const Vec& q_lower, const Vec& q_upper, const Vec& v_limit, const Vec& accel_limit,
                         double dt, double margin, double braking_fraction, double max_braking)
    : n_(static_cast<int>(q_lower.size())) {
  const int n = n_;
  const double k = 1.0 / dt;
  Vec lim2(2 * n);
  lim2.head(n) = q_upper.array() - margin;
  lim2.tail(n) = -(q_lower.array() + margin);
  lim2 = lim2.cwiseMax(-1e6).cwiseMin(1e6);
  Vec two_ab2(2 * n);
  two_ab2.head(n) = 2.0 * braking_fraction * accel_limit;
  two_ab2.tail(n) = 2.0 * braking_fraction * accel_limit;
  Mat I = Mat::Identity(n, n);
  Mat SI(2 * n, n);
  SI << I, -I;
  Mat S = Mat::Zero(6 * n, 2 * n + 1);
  S.block(0, 0, 2 * n, n) = -(k * k) * SI;
  S.block(0, 2 * n, 2 * n, 1) = (k * k) * lim2;
  for (int i = 0; i < 2 * n; ++i) {
    const double cq = two_ab2[i] * (k * k);
    S.block(2 * n + i, 0, 1, n) = -cq * SI.row(i);
    S.block(2 * n + i, n, 1, n) = -cq * dt * SI.row(i);
    S(2 * n + i, 2 * n) = cq * lim2[i];
  }
  S.block(4 * n, n, 2 * n, n) = k * SI;
  // S's nonzeros by row i of the three blocks (row i reads q_j, v_j, j = i mod n, and the
  // constant column)
  coef_ = Vec::Zero(12 * n);
  for (int i = 0; i < 2 * n; ++i) {
    const int j = i % n;
    double* c = coef_.data() + 6 * i;
    c[0] = S(i, j);
    c[1] = S(i, 2 * n);
    c[2] = S(2 * n + i, j);
    c[3] = S(2 * n + i, n + j);
    c[4] = S(2 * n + i, 2 * n);
    c[5] = S(4 * n + i, n + j);
  }
  qv1_ = Vec::Zero(2 * n + 1);
  qv1_[2 * n] = 1.0;
  work_ = Vec::Zero(6 * n);
  vlimk2_.resize(2 * n);
  vlimk2_ << k * v_limit, k * v_limit;
  amax_ = accel_limit;
  nbrake2_ = -max_braking * accel_limit;  // first half of the Python (2n) array
  nlo_ = Vec::Zero(n);
}

bool JointLimits::update(const QPState& s, Eigen::Ref<Mat>, double* l, double* u) {
  const int n = n_;
  // work_ = S [q; v; 1] over S's nonzeros (coef_: the same sums as the dense product, at a
  // fraction of its cost)
  double* w = work_.data();
  for (int i = 0; i < 2 * n; ++i) {
    const int j = i < n ? i : i - n;
    const double qj = s.q[j], vj = s.v[j];
    const double* c = coef_.data() + 6 * i;
    w[i] = c[0] * qj + c[1];
    w[2 * n + i] = c[2] * qj + c[3] * vj + c[4];
    w[4 * n + i] = c[5] * vj;
  }
  if (!std::isfinite(work_.squaredNorm())) return false;
  bounds(u);  // Aᵀ = I: the TorqueQP's (ROWS_IDENTITY)
  for (int i = 0; i < n; ++i) l[i] = -nlo_[i];
  return true;
}

void JointLimits::bounds(double* u) {
  const int n = n_;
  double* bc = work_.data();  // B' (2n), C' (2n)
  for (int i = 0; i < 4 * n; ++i) bc[i] = std::max(bc[i], 0.0);
  double* d = bc + 2 * n;
  const double* V = work_.data() + 4 * n;
  for (int i = 0; i < 2 * n; ++i) {
    // min(√C', k v_max, B'), the square root only where it can be the least: C' > m² (1 + 1e-12)
    // gives √C' > m (the same value without it; the states away from a limit skip all 2n roots)
    const double m = std::min(vlimk2_[i], bc[i]);
    const double di = d[i] > m * m * (1.0 + 1e-12) ? m : std::min(std::sqrt(d[i]), m);
    d[i] = di - V[i];
  }
  double mn = INF;
  for (int i = 0; i < n; ++i) {
    u[i] = std::min(d[i], amax_[i]);
    nlo_[i] = std::min(d[n + i], amax_[i]);
    mn = std::min(mn, u[i] + nlo_[i]);
  }
  if (mn < 0.0) {
    for (int i = 0; i < n; ++i) {
      if (u[i] + nlo_[i] < 0.0) {
        const double cap = -nbrake2_[i];
        const double h_ = std::min(std::max(d[i], -cap), cap);
        nlo_[i] = std::max(std::min(std::max(d[n + i], -cap), cap), 0.025 * cap - h_);
        u[i] = h_;
      }
    }
  }
}

}  // namespace dqt
