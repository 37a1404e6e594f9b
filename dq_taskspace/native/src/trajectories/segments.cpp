// The segmented reference: see segments.hpp.
#include "trajectories/segments.hpp"

#include <algorithm>
#include <cstring>

#include "geometry/dualquat.hpp"

namespace dqt {

namespace {
constexpr double SMALL = 1e-6;  // geometry/dualquat.py _SMALL (the series of sin a / a below it)

// dualquat.py quat_rotate: v + 2 (w (u × v) + u × (u × v))
void quat_rotate(const double* q, const double* v, double* r) {
  const double* u = q + 1;
  double uv[3], uuv[3];
  cross(u, v, uv);
  cross(u, uv, uuv);
  for (int i = 0; i < 3; ++i) r[i] = v[i] + 2.0 * (q[0] * uv[i] + uuv[i]);
}
}  // namespace

void StraightLine::eval(double t, double* x8, double* tw, double* dtw) const {
  const double tau = std::min(std::max(t / T, 0.0), 1.0);  // min_jerk clips τ to [0, 1]
  const double t2 = tau * tau;
  const double s = t2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
  const double ds = 30.0 * t2 * ((1.0 - tau) * (1.0 - tau)) / T;
  const double dds = 60.0 * tau * (1.0 + tau * (-3.0 + 2.0 * tau)) / (T * T);
  // q = q₀ ∘ exp(½ s φ), exp(r) = (cos|r|, sinc|r| r)
  const double r[3] = {0.5 * s * phi[0], 0.5 * s * phi[1], 0.5 * s * phi[2]};
  const double a = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  const double sc = a > SMALL ? std::sin(a) / a : 1.0 - a * a / 6.0;
  const double e[4] = {std::cos(a), sc * r[0], sc * r[1], sc * r[2]};
  double q[4];
  qmul(q0, e, q);
  const double pos[3] = {t0[0] + s * delta[0], t0[1] + s * delta[1], t0[2] + s * delta[2]};
  const double qc[4] = {q[0], -q[1], -q[2], -q[3]};
  const double vd[3] = {ds * delta[0], ds * delta[1], ds * delta[2]};
  const double ad[3] = {dds * delta[0], dds * delta[1], dds * delta[2]};
  double v[3], av[3], wv[3];
  quat_rotate(qc, vd, v);
  quat_rotate(qc, ad, av);
  const double om[3] = {ds * phi[0], ds * phi[1], ds * phi[2]};
  cross(om, v, wv);
  pose8(q, pos, x8);
  for (int i = 0; i < 3; ++i) {
    tw[i] = om[i];
    tw[3 + i] = v[i];
    dtw[i] = dds * phi[i];
    dtw[3 + i] = av[i] - wv[i];
  }
}

int Segments::index(double t) const {
  const auto it = std::upper_bound(starts.begin(), starts.end(), t);
  return std::max(0, static_cast<int>(it - starts.begin()) - 1);
}

void Segments::eval(double t, double* x8, double* tw, double* dtw) {
  if (t <= 0.0 || t >= end()) {
    std::memcpy(x8, t <= 0.0 ? x0 : xend, 8 * sizeof(double));
    std::fill(tw, tw + 6, 0.0);
    std::fill(dtw, dtw + 6, 0.0);
    return;
  }
  const SegmentPiece& p = pieces[index(t)];
  if (p.straight) p.line.eval(t - p.start, x8, tw, dtw);
  else p.traj.eval(t - p.start, x8, tw, dtw);
}

}  // namespace dqt
