// The joint limits (qp/constraints/joint_limits.py, TorqueQP._accel_bounds): box rows on q̈,
//   q̈_lo ≤ q̈ ≤ q̈_hi,
// the acceleration that keeps the position inside [q_lower + margin, q_upper − margin] within
// one step (B'), that can still brake to it at braking_fraction of the acceleration limit (C'),
// capped by the velocity limit (V) and the acceleration limit; when the two bounds cross, the
// braking cap max_braking a_max decides (a bound of at least 2.5 % of the cap stays open).
// With k = 1/dt, per side (upper, then lower mirrored) and s = [q; v; 1]:
//   B' = k² (lim − q),  C' = 2 b a_max k² (lim − q − dt v),  V = k v,
//   q̈_hi = min(min(√C', k v_max, B') − V, a_max).
// With the torque-rate rows present (rate non-empty, τ̇_max [N·m/s] per joint) the braking is
// planned for a bounded jerk J = rate_fraction τ̇_max / Σ_k |M_ik| (joint_limits.py, rated()):
//   q̈_hi = min(φ(v_max (1 − RATED_V_MARGIN) − v), ċ + φ(c − v), (max(d, 0)/dt − v)/dt),
//   φ(e) = J (√(dt² + 2e/J) − dt) (e ≥ 0), e/dt (e < 0),
//   c = √((a_b T/2)² + 2 a_b max(d − dt v, 0)) − a_b T/2,  T = a_b/J,  ċ = max(−a_b v⁺/(c + a_b T/2), −a_b).
#pragma once

#include "qp/constraints/constraint.hpp"

namespace dqt {

// the velocity ceiling under a bounded torque rate is v_max (1 − RATED_V_MARGIN)
// (joint_limits.py RATED_V_MARGIN)
constexpr double RATED_V_MARGIN = 1e-3;

class JointLimits : public Constraint {
 public:
  // q_lower, q_upper [rad], v_limit [rad/s], accel_limit [rad/s²], dt [s], margin [rad]
  JointLimits(const Vec& q_lower, const Vec& q_upper, const Vec& v_limit, const Vec& accel_limit, double dt,
              double margin, double braking_fraction, double max_braking, const Vec& rate = Vec(),
              double rate_fraction = 0.5);
  int rows() const override { return n_; }
  int rows_kind() const override { return ROWS_IDENTITY; }  // A = I
  int active_scalar() const override { return S_ACTIVE_JOINT; }
  bool update(const QPState& s, Eigen::Ref<Mat> At, double* l, double* u) override;

 private:
  void bounds(double* u);  // TorqueQP._accel_bounds: q̈_hi into u, −q̈_lo into nlo_
  // the raw bounds under a bounded torque rate into work_'s d (false: not finite), for n = N
  // (N > 0: fixed trip counts) or the run-time n (N = 0)
  template <int N>
  [[gnu::always_inline]] inline bool rated_n(const QPState& s);
  template <int N>
  [[gnu::always_inline]] inline bool rated_rows(const QPState& s, double* l, double* u);  // rated + clipped
  template <int N>
  DQT_AVX2 bool rated_rows_avx2(const QPState& s, double* l, double* u);  // its AVX2 copy (common.hpp)
  [[gnu::always_inline]] inline void clipped(double* u);  // the accel_limit cap and the braking demand (both paths)

  int n_;
  Vec coef_;      // [B'; C'; V] = S s (S: 6n × (2n + 1)) by its nonzeros, 6 per row i < 2n
  Vec qv1_;       // s = [q; v; 1]
  Vec work_;      // S s, then the bounds' work
  Vec vlimk2_, amax_, nbrake2_, nlo_;
  double dt_;
  Vec lim2_, ab2_, jrate2_;  // the limits less the margin (signed), a_b and rate_fraction τ̇_max per side (2n)
  Vec fast_, vceil_;  // rated_n's test of the joints far from their limits (six arrays of 2n), v_c per row
  double kdt_ = 0.0;  // 1/dt
};

}  // namespace dqt
