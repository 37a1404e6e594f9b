// The torque QP's cost of one step (qp/problem.py: P and p of the stacked least squares),
// TorqueQP's qp_data (torque_qp.hpp).
#include <cmath>

#include "qp/torque_qp.hpp"

namespace dqt {

// P, p of the stacked least squares (torque_qp.hpp):
//   P = GᵀG + w_p I,  p = Gᵀg + w_p (k_p (q − q_home) + k_d v − δ),
//   G = [W½J; √w_τ M] ((6 + n) × n),  g = [W½(J̇q̇ − a*); √w_τ h],
// G and g stored column by column with a zero row that pads each column to an even length
// (GP_LD rows), so that every entry of P's upper triangle (mirrored) and of p is one
// vectorised dot product over the padded column; false when an input is not finite (a NaN or
// ∞ in J, M, h, q, v, J̇q̇ or a* reaches P's diagonal or p)
bool TorqueQP::qp_data(const QPInput& in) {
  return n_ == 7 ? qp_data_n<7>(in) : n_ == 6 ? qp_data_n<6>(in) : qp_data_n<0>(in);
}

namespace {
// x · y over L entries (L > 0 fixed: Eigen's unrolled, vectorised sum; L = 0: run-time len)
template <int L>
inline double dot_n(const double* x, const double* y, int len) {
  if constexpr (L > 0) {
    return Eigen::Map<const Eigen::Matrix<double, L, 1>, Eigen::Aligned16>(x).dot(
        Eigen::Map<const Eigen::Matrix<double, L, 1>, Eigen::Aligned16>(y));
  } else {
    return Eigen::Map<const Vec, Eigen::Aligned16>(x, len).dot(Eigen::Map<const Vec, Eigen::Aligned16>(y, len));
  }
}

// the padded column length of G for n joints
constexpr int g_len(int n) { return ((6 + n + 1) / 2) * 2; }
}  // namespace

// qp_data for n = N (N > 0: fixed sizes, the loops unrolled) or the run-time n (N = 0)
template <int N>
bool TorqueQP::qp_data_n(const QPInput& in) {
  const int n = N > 0 ? N : n_;
  constexpr int LN = N > 0 ? g_len(N) : 0;
  const int len = g_len(n);
  const double wp = w_posture_ * in.posture_scale, swt = sqrt_w_tau_;
  double* G = G_;
  double* g = g_;
  const double* Jd = in.J.data();
  const double* Md = in.M.data();
#pragma GCC unroll 12
  for (int j = 0; j < n; ++j) {
    double* Gj = G + GP_LD * j;
    for (int i = 0; i < 6; ++i) Gj[i] = Jd[6 * j + i] * sw_[i];
    for (int k = 0; k < n; ++k) Gj[6 + k] = swt * Md[n * j + k];
  }
  for (int i = 0; i < 6; ++i) g[i] = (in.jdqd[i] - in.accel[i]) * sw_[i];
  for (int k = 0; k < n; ++k) g[6 + k] = swt * in.h[k];
  double* P = P_.data();
  double* p = p_.data();
  double chk = 0.0;
#pragma GCC unroll 12
  for (int j = 0; j < n; ++j) {
    const double* Gj = G + GP_LD * j;
#pragma GCC unroll 12
    for (int i = 0; i <= j; ++i) {
      const double pij = dot_n<LN>(G + GP_LD * i, Gj, len);
      P[i + n * j] = pij;
      P[j + n * i] = pij;
    }
    P[j + n * j] += wp;
    double post = posture_kp_ * (in.q[j] - q_home_[j]) + posture_kd_ * in.v[j];
    if (in.posture_delta) post -= (*in.posture_delta)[j];  // the posture reference: q̈_post += δ
    p[j] = dot_n<LN>(Gj, g, len) + wp * post;
    chk += P[j + n * j] + p[j];
  }
  return std::isfinite(chk);
}

}  // namespace dqt
