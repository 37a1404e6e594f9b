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
  if constexpr (N > 0) {
    // two entries at a time (the dot products below load G in pairs: two 8-byte stores read
    // back by one 16-byte load would not be forwarded from the store buffer)
    using P2 = Eigen::Matrix<double, 2, 1>;
    using A2 = Eigen::Map<P2, Eigen::Aligned16>;
    const P2 w01(sw_[0], sw_[1]), w23(sw_[2], sw_[3]), w45(sw_[4], sw_[5]);
    auto column = [&](double* Gj, const double* Jj, const double* Mj) {
      A2{Gj} = Eigen::Map<const P2>(Jj).cwiseProduct(w01);
      A2{Gj + 2} = Eigen::Map<const P2>(Jj + 2).cwiseProduct(w23);
      A2{Gj + 4} = Eigen::Map<const P2>(Jj + 4).cwiseProduct(w45);
#pragma GCC unroll 12
      for (int k = 0; k + 1 < N; k += 2) A2{Gj + 6 + k} = swt * Eigen::Map<const P2>(Mj + k);
      if constexpr (N % 2 == 1) A2{Gj + 5 + N} = P2(swt * Mj[N - 1], 0.0);  // and the padding 0
    };
#pragma GCC unroll 12
    for (int j = 0; j < N; ++j) column(G + GP_LD * j, Jd + 6 * j, Md + N * j);
    const double r[6] = {in.jdqd[0] - in.accel[0], in.jdqd[1] - in.accel[1], in.jdqd[2] - in.accel[2],
                         in.jdqd[3] - in.accel[3], in.jdqd[4] - in.accel[4], in.jdqd[5] - in.accel[5]};
    column(g, r, in.h.data());
  } else {
    for (int j = 0; j < n; ++j) {
      double* Gj = G + GP_LD * j;
      for (int i = 0; i < 6; ++i) Gj[i] = Jd[6 * j + i] * sw_[i];
      for (int k = 0; k < n; ++k) Gj[6 + k] = swt * Md[n * j + k];
    }
    for (int i = 0; i < 6; ++i) g[i] = (in.jdqd[i] - in.accel[i]) * sw_[i];
    for (int k = 0; k < n; ++k) g[6 + k] = swt * in.h[k];
  }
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
