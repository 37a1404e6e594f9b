// The joint limits' rows (joint_limits.hpp).
#include "qp/constraints/joint_limits.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dqt {

namespace {
constexpr double FAST_MARGIN = 1e-9;  // rated_n's test: thresholds raised against round-off
}  // namespace

JointLimits::JointLimits(const Vec& q_lower, const Vec& q_upper, const Vec& v_limit, const Vec& accel_limit,
                         double dt, double margin, double braking_fraction, double max_braking,
                         const Vec& rate, double rate_fraction)
    : n_(static_cast<int>(q_lower.size())), dt_(dt) {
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
  lim2_ = lim2;
  ab2_ = 0.5 * two_ab2;
  if (rate.size()) {
    if (rate.size() != n || n > NMAX) throw std::invalid_argument("joint limits: torque rate size (n <= NMAX)");
    jrate2_.resize(2 * n);
    jrate2_ << rate_fraction * rate, rate_fraction * rate;
    // rated_n's test of the joints far from their limits, per row i (a = a_max, J = J_rs / rs):
    // [a (1 + m), dt a (1 + m), a²/(2 J_rs) (1 + m), dt (a + a_b) (1 + m),
    //  (a + a_b)²/(2 J_rs) (1 + m), a_b²/(2 J_rs)]
    const double up = 1.0 + FAST_MARGIN;
    fast_.resize(12 * n);
    vceil_.resize(2 * n);
    const int n2 = 2 * n;
    for (int i = 0; i < n2; ++i) {
      const double a = accel_limit[i % n], ab = ab2_[i], jr = jrate2_[i], aab = a + ab;
      double* f = fast_.data() + i;  // six arrays of 2n (rated_n reads them row by row)
      f[0] = a * up;
      f[n2] = dt * a * up;
      f[2 * n2] = a * a / (2.0 * jr) * up;
      f[3 * n2] = dt * aab * up;
      f[4 * n2] = aab * aab / (2.0 * jr) * up;
      f[5 * n2] = 0.5 * ab * ab / jr;
      vceil_[i] = vlimk2_[i] * (dt * (1.0 - RATED_V_MARGIN));
    }
    kdt_ = k;
  }
}

bool JointLimits::update(const QPState& s, Eigen::Ref<Mat>, double* l, double* u) {
  const int n = n_;
  if (jrate2_.size()) {  // Aᵀ = I: the TorqueQP's (ROWS_IDENTITY)
    if (n == 7) return have_avx2() ? rated_rows_avx2<7>(s, l, u) : rated_rows<7>(s, l, u);
    return rated_rows<0>(s, l, u);
  }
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
  bounds(u);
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
  clipped(u);
}

namespace {
// φ(e): the largest q̈ from which q̈ ramps to 0 at jerk J before the velocity margin e is used
// up, J (√(dt² + 2e/J) − dt) written 2e / (dt + √(dt² + 2e/J)) (the same value without the
// cancellation of the first form when 2e/J ≪ dt²; e/dt as J → ∞)
inline double phi(double e, double jerk, double dt) {
  return e > 0.0 ? 2.0 * e / (dt + std::sqrt(dt * dt + 2.0 * e / jerk)) : e / dt;
}
}  // namespace

// The rows of one joint j (the upper side i = j, the lower i = n + j) whose both raw bounds
// are at least a_max need no more than that: clipped() then gives u = −l = a_max whatever their
// values (the braking branch needs u + (−l) < 0). Each of the three terms of q̈_hi (the
// module's formula) is ≥ a_max when (a sufficient test, without a root or a division; the
// thresholds are raised by FAST_MARGIN against round-off, so a state the test passes is inside
// them by far more than the full formula's rounding):
//   (max(d, 0)/dt − v)/dt ≥ a_max;
//   φ(v_c − v) ≥ a_max  ⇔  v_c − v ≥ dt a_max + a_max²/(2J);
//   ċ + φ(c − v) ≥ a_max  ⇐  ċ ≥ −a_b and c − v ≥ E = dt (a_max + a_b) + (a_max + a_b)²/(2J),
//     c ≥ v + E  ⇔  v + E + a_b T/2 ≤ 0  or  (v + E + a_b T/2)² ≤ (a_b T/2)² + 2 a_b D.
// The other joints (near a limit, or moving fast towards it) take the formula itself; the
// bounds are the same as the formula's in every case (tests/unit/test_joint_limits_rate.py).
// the rows under a bounded torque rate: rated, then clipped, for n = N (N > 0: fixed trip
// counts) or the run-time n (N = 0); in two copies for n = 7, the baseline's and AVX2's
// (common.hpp: the same results bit for bit)
template <int N>
bool JointLimits::rated_rows(const QPState& s, double* l, double* u) {
  const int n = N > 0 ? N : n_;
  if (!rated_n<N>(s)) return false;
  clipped(u);
  for (int i = 0; i < n; ++i) l[i] = -nlo_[i];
  return true;
}

template <int N>
DQT_AVX2 bool JointLimits::rated_rows_avx2(const QPState& s, double* l, double* u) {
  return rated_rows<N>(s, l, u);
}

template <int N>
bool JointLimits::rated_n(const QPState& s) {
  const int n = N > 0 ? N : n_, n2 = 2 * n;
  const double dt = dt_;
  double* d = work_.data() + 2 * n;
  // per row i (upper sides, then the mirrored lower): rs = Σ_k |M_jk|, q and v towards the
  // limit, the test's margin (≥ 0: far); plain loops over arrays (vectorised)
  double rs[2 * NMAX], q2[2 * NMAX], v2[2 * NMAX], far[2 * NMAX];
  for (int j = 0; j < n; ++j) rs[j] = 0.0;
  for (int k = 0; k < n; ++k) {  // the row sums, column by column (mk[j] = M(j, k))
    const double* mk = s.M.data() + static_cast<Eigen::Index>(n) * k;
    for (int j = 0; j < n; ++j) rs[j] += std::abs(mk[j]);
  }
  double check = 0.0;
  for (int j = 0; j < n; ++j) {
    rs[n + j] = rs[j];
    q2[j] = s.q[j];
    q2[n + j] = -s.q[j];
    v2[j] = s.v[j];
    v2[n + j] = -s.v[j];
    check += (s.q[j] + s.v[j] + rs[j]) * 0.0;  // a NaN or ∞ among them: not finite
  }
  const double* f0 = fast_.data();
  const double *f1 = f0 + n2, *f2 = f1 + n2, *f3 = f2 + n2, *f4 = f3 + n2, *f5 = f4 + n2;
  const double kdt = kdt_;
  for (int i = 0; i < n2; ++i) {
    const double dist = lim2_[i] - q2[i];
    const double half = f5[i] * rs[i];  // a_b T/2
    const double e3 = v2[i] + f3[i] + f4[i] * rs[i] + half;
    const double D = std::max(dist - dt * v2[i], 0.0);
    const double t1 = (std::max(dist, 0.0) * kdt - v2[i]) * kdt - f0[i];
    const double t2 = vceil_[i] - v2[i] - (f1[i] + f2[i] * rs[i]);
    const double t3 = std::max(-e3, (half * half + 2.0 * ab2_[i] * D) * (1.0 - FAST_MARGIN) - e3 * e3);
    // a row of M of (near) zero sum: J = τ̇/rs overflows; such a joint is never "far" (it
    // takes the formula, as the Python's does)
    const double big = rs[i] * std::numeric_limits<double>::max() > jrate2_[i] ? 0.0 : -1.0;
    far[i] = std::min(std::min(std::min(t1, t2), t3), big);
  }
  for (int j = 0; j < n; ++j) {
    if (far[j] >= 0.0 && far[n + j] >= 0.0) {
      d[j] = amax_[j];
      d[n + j] = amax_[j];
      continue;
    }
    for (int i = j; i < n2; i += n) {
      const double jerk = jrate2_[i] / rs[i], ab = ab2_[i];
      const double dist = lim2_[i] - q2[i];
      const double half = 0.5 * ab * (ab / jerk);
      const double c = std::sqrt(half * half + 2.0 * ab * std::max(dist - dt * v2[i], 0.0)) - half;
      const double cdot = std::max(-ab * std::max(v2[i], 0.0) / (c + half), -ab);
      const double hi = std::min(phi(vceil_[i] - v2[i], jerk, dt), cdot + phi(c - v2[i], jerk, dt));
      d[i] = std::min(hi, (std::max(dist, 0.0) / dt - v2[i]) / dt);
      check += d[i] * 0.0;
    }
  }
  return std::isfinite(check);
}

inline void JointLimits::clipped(double* u) {
  const int n = n_;
  const double* d = work_.data() + 2 * n;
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
