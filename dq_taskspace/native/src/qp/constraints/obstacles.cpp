// Obstacle rows and shape distances: see obstacles.hpp.
#include "qp/constraints/obstacles.hpp"

#include <stdexcept>

namespace dqt {

namespace {
constexpr double OSQP_INF = 1e30;  // torque_qp.py _OSQP_INF

inline double dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// H = (P − n nᵀ) / L with P = diag(mask)
inline void curvature(const double* n, const double* mask, double L, double* H) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) H[3 * i + j] = ((i == j ? mask[i] : 0.0) - n[i] * n[j]) / L;
}
}  // namespace

void shape_distance(const Shape& s, const double* p, double r, Distance& out) {
  out.flat = true;
  if (s.kind == SHAPE_PLANE) {
    const double e[3] = {p[0] - s.a[0], p[1] - s.a[1], p[2] - s.a[2]};
    out.d = dot3(s.b, e) - r;
    for (int i = 0; i < 3; ++i) out.n[i] = s.b[i];
    return;
  }
  if (s.kind == SHAPE_SPHERE) {
    const double e[3] = {p[0] - s.a[0], p[1] - s.a[1], p[2] - s.a[2]};
    const double L = std::sqrt(dot3(e, e));
    if (L < 1e-12) {
      out.d = -s.radius - r;
      out.n[0] = out.n[1] = 0.0;
      out.n[2] = 1.0;
      return;
    }
    for (int i = 0; i < 3; ++i) out.n[i] = e[i] / L;
    out.d = L - s.radius - r;
    const double ones[3] = {1.0, 1.0, 1.0};
    curvature(out.n, ones, L, out.H);
    out.flat = false;
    return;
  }
  // box
  double sgn[3], o[3], mask[3], e[3];
  bool any = false;
  for (int i = 0; i < 3; ++i) {
    const double half = 0.5 * s.b[i];
    const double rel = p[i] - s.a[i];
    sgn[i] = rel >= 0.0 ? 1.0 : -1.0;
    o[i] = std::abs(rel) - half;
    mask[i] = o[i] > 0.0 ? 1.0 : 0.0;
    any = any || o[i] > 0.0;
  }
  if (any) {
    for (int i = 0; i < 3; ++i) e[i] = (mask[i] != 0.0 ? o[i] : 0.0) * sgn[i];
    const double L = std::sqrt(dot3(e, e));
    for (int i = 0; i < 3; ++i) out.n[i] = e[i] / L;
    out.d = L - r;
    curvature(out.n, mask, L, out.H);
    out.flat = false;
    return;
  }
  int k = 0;  // np.argmax: the first largest
  for (int i = 1; i < 3; ++i)
    if (o[i] > o[k]) k = i;
  out.n[0] = out.n[1] = out.n[2] = 0.0;
  out.n[k] = sgn[k];
  out.d = o[k] - r;
}

ObstacleAvoidance::ObstacleAvoidance(const ObstacleConfig& cfg)
    : kin_(new SphereKinematics(cfg.model, cfg.frames)),
      radius_(cfg.radius),
      shapes_(cfg.shapes),
      kp_(cfg.kp),
      kd_(cfg.kd),
      activation_(cfg.activation) {
  k_ = kin_->count();
  nv_ = kin_->nv();
  if (static_cast<int>(radius_.size()) != k_) throw std::invalid_argument("obstacle rows: one radius per sphere");
  if (shapes_.empty()) throw std::invalid_argument("obstacle rows: no obstacle");
  p_.assign(3 * k_, 0.0);
  pd_.assign(3 * k_, 0.0);
  b_.assign(3 * k_, 0.0);
  J_.assign(3 * nv_ * k_, 0.0);
}

bool ObstacleAvoidance::update(const QPState& s, Eigen::Ref<Mat> At, double* lower, double* upper) {
  kin_->compute(s.q, s.v, p_.data(), pd_.data(), J_.data(), b_.data());
  const int k = k_, nv = nv_;
  bool ok = true;
  Distance dist;
  for (int j = 0; j < static_cast<int>(shapes_.size()); ++j) {
    const Shape& ob = shapes_[j];
    for (int i = 0; i < k; ++i) {
      const int r = j * k + i;
      for (int c = 0; c < nv; ++c) At(c, r) = 0.0;
      lower[r] = -OSQP_INF;
      upper[r] = OSQP_INF;
      shape_distance(ob, p_.data() + 3 * i, radius_[i], dist);
      const double gap = dist.d - ob.margin;
      if (gap > activation_) continue;
      const double* pd = pd_.data() + 3 * i;
      const double* Ji = J_.data() + 3 * nv * i;
      const double* n = dist.n;
      for (int c = 0; c < nv; ++c) {
        const double a = n[0] * Ji[c] + n[1] * Ji[nv + c] + n[2] * Ji[2 * nv + c];
        At(c, r) = a;
        ok = ok && std::isfinite(a);
      }
      const double ddot = dot3(n, pd);
      double pHp = 0.0;
      if (!dist.flat) {
        const double* H = dist.H;
        const double w[3] = {pd[0] * H[0] + pd[1] * H[3] + pd[2] * H[6], pd[0] * H[1] + pd[1] * H[4] + pd[2] * H[7],
                             pd[0] * H[2] + pd[1] * H[5] + pd[2] * H[8]};
        pHp = dot3(w, pd);
      }
      const double lo = -dot3(n, b_.data() + 3 * i) - pHp - kd_ * ddot - kp_ * gap;
      // torque_qp.py _rows_ok: a NaN or +inf lower bound is not usable; −inf is no bound
      if (!(INF - lo >= 0.0)) ok = false;
      lower[r] = std::max(lo, -OSQP_INF);
    }
  }
  return ok;
}

}  // namespace dqt
