// The torque QP (qp/torque_qp.py TorqueQP, solver "osqp"), step for step: over the joint
// accelerations q̈ (n), the stacked least squares
//   min ½ |G q̈ + r|²,  G = [W½ J; √w_τ M; √w_p I],  r = [W½ (J̇q̇ − a*); √w_τ h; √w_p (posture)],
// i.e. P = GᵀG, p = Gᵀr, under the rows of its constraint objects (qp/constraints/: the torque
// limits, the joint limits, ...), with τ = M q̈ + h. The closed form when it is feasible
// (unconstrained_first), else OSQP's update + warm-started solve, the exact active-set refinement
// (TorqueQP._refine), the torque check and the safe-torque fallback clip(h − c M v).
//
// Writes τ, q̈, the active flags, the status scalars of the output block (common.hpp Layout).
// No allocation after construction: the KKT systems use fixed-capacity Eigen matrices.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/LU>

#include "common.hpp"
#include "qp/constraints/constraint.hpp"
#include "qp/constraints/obstacles.hpp"
#include "robot/geometry.hpp"
#include "qp/osqp_api.hpp"

namespace dqt {

class RobotTerms;

// TorqueQP.__init__'s constants (sizes checked by the Controller)
struct QPConfig {
  std::vector<double> tau_limit, q_home, v_limit, accel_limit, q_lower, q_upper, task_weight;
  double w_posture = 0, w_tau = 0, posture_kp = 0, posture_kd = 0, dt = 1e-3, position_margin = 0;
  double max_braking = 4, fallback_damping = 10, braking_fraction = 1, rate_fraction = 0.5;
  bool unconstrained_first = false;
  // a dense primal active-set solve before OSQP (issue 22 item 1), warm-started from the last
  // step's active set; OSQP stays the fallback when it does not converge
  bool active_set = false;
  std::vector<std::pair<std::string, double>> osqp_settings;  // name, value (osqp_api.hpp)
  std::shared_ptr<ObstacleConfig> obstacles;  // the obstacle rows after the joint rows, or none
  // τ̇_max [N·m/s] (n) of the torque-rate rows after the joint rows (torque_rate.hpp); empty: none
  std::vector<double> torque_rate;
  std::shared_ptr<WholeArmConfig> whole_arm;  // the whole-arm rows (instead of the spheres), or none
};

// one step's inputs: the State (M, h less the observer's estimate, J, J̇q̇), the law's a* (6),
// the posture weight's scale, (q, v), the posture reference's offset δ (nullptr: none)
struct QPInput {
  const Mat& M;
  const Vec& h;
  const Mat& J;
  const double* jdqd;
  const double* accel;
  double posture_scale;
  const double* q;
  const double* v;
  const Vec* posture_delta;
};

class TorqueQP {
 public:
  TorqueQP(const QPConfig& cfg, const std::string& osqp_path, RobotTerms& robot, double* out, const Layout& lay);
  ~TorqueQP();
  TorqueQP(const TorqueQP&) = delete;
  TorqueQP& operator=(const TorqueQP&) = delete;

  // TorqueQP.solve: τ, q̈ and the diagnostics into the output block
  void solve(const QPInput& in);
  // everything carried between steps to its state after construction: the counters, the warm
  // start, and OSQP's internals (the set-up's placeholder data and so its scaling, ρ as set up
  // with its factorisation, zero iterates)
  void reset();
  // the torque the arm holds [N·m] (n): the torque-rate rows' τ_prev of the next step (a loop
  // continued from a run's end); nullptr: the gravity torque of that step's posture
  void hold(const double* tau) {
    have_tau_prev_ = tau != nullptr;
    if (tau) tau_prev_ = Eigen::Map<const Vec>(tau, n_);
  }

  long fallbacks = 0, solves = 0, skipped = 0, inaccurates = 0, active_set_solves = 0;
  // the last step's row bounds l ≤ A q̈ ≤ u (m each; the constraints' rows in their order),
  // NaN on the torque-type rows of a step whose closed form met them without making them
  void last_bounds(Vec& lower, Vec& upper) const;

 private:
  void setup_osqp(const std::vector<std::pair<std::string, double>>& settings);
  bool qp_data(const QPInput& in);
  template <int N>
  [[gnu::always_inline]] inline bool qp_data_n(const QPInput& in);
  template <int N>
  DQT_AVX2 bool qp_data_avx2(const QPInput& in);  // qp_data_n's AVX2 copy (common.hpp)
  bool constraint_rows(const QPInput& in, bool tau_rows);
  void mass_rows();
  template <typename VecT>
  bool dposv(const Mat& A, const VecT& b, Vec& x, double* L);
  void result(const Vec& tau, const Vec& qdd, int status, int osqp_status, long iters, double dt_s, bool fallback,
              const Vec& excess_or_tau, bool excess_mode, bool have_side = false);
  bool unconstrained(long iters, double dt_s);
  template <int N>
  [[gnu::always_inline]] inline bool unconstrained_n(long iters, double dt_s);
  template <int N>
  DQT_AVX2 bool unconstrained_avx2(long iters, double dt_s);  // its AVX2 copy (common.hpp)
  void closed_form();
  template <int N>
  [[gnu::always_inline]] inline void closed_form_n();
  template <int N>
  DQT_AVX2 void closed_form_avx2();  // its AVX2 copy (common.hpp)
  double violation(const Vec& xr);
  void active_guess(const Vec& y);
  bool refine(const Vec& y);
  bool refine_loop(int iters);
  int most_violated(double& wmax);
  int worst_multiplier(const double* nu, int m, double& nu_min, double& nu_absmax) const;
  bool active_set_solve();
  bool active_set_loop(int iters);
  void schur_add(int m, int r);
  void schur_drop(int m, int c);
  bool schur_solve(int m);
  void finish(const Vec& qdd_in, int status, long iters, double dt_s, int osqp_status, bool have_side);
  void fallback(int status, int osqp_status, long iters, double dt_s);
  void osqp_solve();
  bool rate_clip(Vec& tau) const;

  OsqpApi osqp_;
  OSQPSolver* solver_ = nullptr;
  RobotTerms& robot_;
  double* out_;
  const Layout& lay_;
  int n_ = 0, m_ = 0;  // variables, stacked rows
  std::vector<std::unique_ptr<Constraint>> cons_;
  std::vector<int> row0_;  // first row of each constraint
  std::vector<int> nrows_, kind_, slot_;  // each constraint's rows(), rows_kind(), active_scalar() (fixed)
  const QPInput* in_ = nullptr;
  Vec tau_lim_, q_home_, act_tol_;
  double w_posture_ = 0, w_tau_ = 0, posture_kp_ = 0, posture_kd_ = 0, damp_ = 10;
  double sw_[6] = {};
  double sqrt_w_tau_ = 0.0;
  bool unconstrained_first_ = false, have_last_qdd_ = false, active_set_ = false;
  Vec last_side_;  // the last solved step's active set (the active-set solve's warm start)
  // the torque-rate rows' bound τ̇_max Δt [N·m] (empty: no such rows) and the last command
  Vec rate_step_, tau_prev_;
  bool have_tau_prev_ = false;
  Mat P_, At_;  // P, Aᵀ
  Vec p_, l_, u_, last_qdd_, x_osqp_, y_osqp_, xr_, tau_, qdd_, excess_, Mv_, Axv_, side_;
  bool mass_rows_ = false;   // this step's M written into At_ for the ROWS_MASS rows
  bool tau_rows_made_ = false;  // this step's ROWS_MASS l_, u_ made (a step that needs a solve)
  std::vector<int> act_;
  std::vector<double> Ax_, Px_, zeros_;
  std::vector<double> ones_, lo0_, hi0_;  // OSQP's placeholder data: P, A entries 1, l = −1, u = 1
  double rho0_ = 0.1;                     // ρ of the settings
  double chol_[NMAX * NMAX] = {};   // dposv's Cholesky factor, row-major
  double cholP_[NMAX * NMAX] = {};  // P's Cholesky factor (the active-set solve's)
  double ldlL_[NMAX * NMAX] = {}, ldlDinv_[NMAX] = {};  // P's LDLᵀ factor (the closed form's)
  Vec x0_;                          // the unconstrained optimum −P⁻¹p of this step
  bool have_x0_ = false;
  // P's LDLᵀ factor of this step made (once a step), and P positive definite; cholP_ made
  bool have_ldlt_ = false, ldlt_ok_ = false, have_cholP_ = false;
  double schurV_[NMAX * NMAX] = {}, schurS_[NMAX * NMAX] = {}, schurL_[NMAX * NMAX] = {}, nu_[NMAX] = {},
         schurB_[NMAX] = {};  // the active-set solve's Schur form (schur_add)
  KMat K_;
  KVec rhs_, sol_;
  Eigen::PartialPivLU<KMat> lu_;
  Eigen::PartialPivLU<NMat> lu_n_;
};

}  // namespace dqt
