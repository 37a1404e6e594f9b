// Whole-arm rows: see whole_arm.hpp.
#include "qp/constraints/whole_arm.hpp"

#include <stdexcept>

namespace dqt {

namespace {
constexpr double OSQP_INF = 1e30;  // torque_qp.py _OSQP_INF
}

WholeArmAvoidance::WholeArmAvoidance(const WholeArmConfig& cfg)
    : geom_(new ArmGeometry(cfg)), kp_(cfg.kp), kd_(cfg.kd) {
  if (cfg.pairs.empty()) throw std::invalid_argument("whole-arm rows: no pair");
  for (const GeomPair& p : cfg.pairs) {
    margin_.push_back(p.margin);
    act_.push_back(p.self ? cfg.self_activation : cfg.activation);
  }
  row_.assign(geom_->nv(), 0.0);
  look_.assign(geom_->nv(), 0.0);
}

bool WholeArmAvoidance::update(const QPState& s, Eigen::Ref<Mat> At, double* lower, double* upper) {
  geom_->update(s.q, s.v);
  const int nv = geom_->nv(), P = geom_->pairs();
  bool ok = true;
  PairRow pr;
  auto put = [&](int r, const double* a, const PointRow& pt, int k) {
    const double gap = pt.s - margin_[k];
    if (gap > act_[k]) return;
    for (int c = 0; c < nv; ++c) {
      At(c, r) = a[c];
      ok = ok && std::isfinite(a[c]);
    }
    const double lo = -pt.drift - kd_ * pt.ddot - kp_ * gap;
    if (!(INF - lo >= 0.0)) ok = false;
    lower[r] = std::max(lo, -OSQP_INF);
  };
  for (int r = 0; r < 2 * P; ++r) {
    for (int c = 0; c < nv; ++c) At(c, r) = 0.0;
    lower[r] = -OSQP_INF;
    upper[r] = OSQP_INF;
  }
  for (int k = 0; k < P; ++k) {
    if (geom_->lower_bound(k) - margin_[k] > act_[k]) continue;
    geom_->row(k, row_.data(), look_.data(), pr);
    put(k, row_.data(), pr.witness, k);
    if (pr.has_look) put(P + k, look_.data(), pr.look, k);
  }
  return ok;
}

}  // namespace dqt
