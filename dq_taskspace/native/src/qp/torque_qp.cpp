// The torque QP (torque_qp.hpp), qp/torque_qp.py step for step.
#include "qp/torque_qp.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "qp/cholesky.hpp"
#include "qp/constraints/joint_limits.hpp"
#include "qp/constraints/torque_limits.hpp"
#include "qp/constraints/torque_rate.hpp"
#include "qp/constraints/whole_arm.hpp"
#include "robot/robot.hpp"

namespace dqt {

namespace {
Vec vec_of(const std::vector<double>& a) { return Eigen::Map<const Vec>(a.data(), static_cast<Eigen::Index>(a.size())); }
}  // namespace

TorqueQP::TorqueQP(const QPConfig& cfg, const std::string& osqp_path, RobotTerms& robot, double* out,
                   const Layout& lay)
    : osqp_(osqp_path), robot_(robot), out_(out), lay_(lay) {
  const int n = lay.n;
  n_ = n;
  tau_lim_ = vec_of(cfg.tau_limit);
  q_home_ = vec_of(cfg.q_home);
  w_posture_ = cfg.w_posture;
  w_tau_ = cfg.w_tau;
  posture_kp_ = cfg.posture_kp;
  posture_kd_ = cfg.posture_kd;
  damp_ = cfg.fallback_damping;
  unconstrained_first_ = cfg.unconstrained_first;
  active_set_ = cfg.active_set;
  for (int i = 0; i < 6; ++i) sw_[i] = std::sqrt(cfg.task_weight[i]);
  sqrt_w_tau_ = std::sqrt(cfg.w_tau);
  // the constraint objects, stacked in this order
  cons_.push_back(std::make_unique<TorqueLimits>(tau_lim_));  // first: unconstrained_n skips its test
  cons_.push_back(std::make_unique<JointLimits>(vec_of(cfg.q_lower), vec_of(cfg.q_upper), vec_of(cfg.v_limit),
                                                vec_of(cfg.accel_limit), cfg.dt, cfg.position_margin,
                                                cfg.braking_fraction, cfg.max_braking, vec_of(cfg.torque_rate),
                                                cfg.rate_fraction));  // braking planned for the rate rows
  if (!cfg.torque_rate.empty()) {  // |τ − τ_prev| ≤ τ̇_max Δt (torque_rate.hpp)
    if (static_cast<int>(cfg.torque_rate.size()) != n) throw std::invalid_argument("torque_rate size");
    auto tr = std::make_unique<TorqueRate>(vec_of(cfg.torque_rate), cfg.dt);
    rate_step_ = tr->step();
    cons_.push_back(std::move(tr));
  }
  tau_prev_ = Vec::Zero(n);
  if (cfg.obstacles) {
    auto ob = std::make_unique<ObstacleAvoidance>(*cfg.obstacles);
    if (ob->nv() != n) throw std::invalid_argument("obstacle sphere model: nv differs from the controller's");
    cons_.push_back(std::move(ob));
  }
  if (cfg.whole_arm) {
    auto wa = std::make_unique<WholeArmAvoidance>(*cfg.whole_arm);
    if (wa->nv() != n) throw std::invalid_argument("whole-arm model: nv differs from the controller's");
    cons_.push_back(std::move(wa));
  }
  m_ = 0;
  for (const auto& c : cons_) {
    row0_.push_back(m_);
    nrows_.push_back(c->rows());
    kind_.push_back(c->rows_kind());
    slot_.push_back(c->active_scalar());
    m_ += c->rows();
  }
  const int m = m_;
  act_tol_ = -1e-6 * tau_lim_;
  l_ = Vec::Zero(m);
  u_ = Vec::Zero(m);
  P_ = Mat::Zero(n, n);
  p_ = Vec::Zero(n);
  At_ = Mat::Zero(n, m);  // Aᵀ: row j = CSC column j of A
  Ax_.assign(static_cast<size_t>(m) * n, 0.0);
  Px_.assign(n * (n + 1) / 2, 0.0);
  zeros_.assign(std::max(n, m), 0.0);
  last_qdd_ = Vec::Zero(n);
  x_osqp_ = Vec::Zero(n);
  y_osqp_ = Vec::Zero(m);
  xr_ = Vec::Zero(n);
  x0_ = Vec::Zero(n);
  tau_ = Vec::Zero(n);
  qdd_ = Vec::Zero(n);
  excess_ = Vec::Zero(n);
  Mv_ = Vec::Zero(n);
  Axv_ = Vec::Zero(m);
  side_ = Vec::Zero(m);
  last_side_ = Vec::Zero(m);
  act_.assign(m, 0);
  for (size_t c = 0; c < cons_.size(); ++c)  // the ROWS_IDENTITY rows' Aᵀ = I, constant
    if (cons_[c]->rows_kind() == ROWS_IDENTITY) At_.middleCols(row0_[c], cons_[c]->rows()).setIdentity();
  setup_osqp(cfg.osqp_settings);  // TorqueQP._setup_osqp: dense fixed patterns, placeholder data
}

TorqueQP::~TorqueQP() {
  if (solver_) osqp_.cleanup(solver_);
}

void TorqueQP::setup_osqp(const std::vector<std::pair<std::string, double>>& settings) {
  const int n = n_, m = m_;
  OSQPSettings s;
  osqp_.set_default_settings(&s);
  for (const auto& kv : settings) set_osqp_setting(s, kv.first, kv.second);
  rho0_ = s.rho;
  // P: upper triangle, column j holds rows 0..j; A dense, all m n entries
  std::vector<OSQPInt> Pp(n + 1), Pi, Ap(n + 1), Ai;
  std::vector<OSQPFloat> Pxv, Axv;
  ones_.assign(std::max(Px_.size(), Ax_.size()), 1.0);
  lo0_.assign(m, -1.0);
  hi0_.assign(m, 1.0);
  for (int j = 0; j < n; ++j) {
    Pp[j] = static_cast<OSQPInt>(Pi.size());
    for (int i = 0; i <= j; ++i) {
      Pi.push_back(i);
      Pxv.push_back(1.0);
    }
    Ap[j] = static_cast<OSQPInt>(Ai.size());
    for (int i = 0; i < m; ++i) {
      Ai.push_back(i);
      Axv.push_back(1.0);
    }
  }
  Pp[n] = static_cast<OSQPInt>(Pi.size());
  Ap[n] = static_cast<OSQPInt>(Ai.size());
  OSQPCscMatrix P{n, n, Pp.data(), Pi.data(), Pxv.data(), Pp[n], -1, 0};
  OSQPCscMatrix A{m, n, Ap.data(), Ai.data(), Axv.data(), Ap[n], -1, 0};
  OSQPInt err = osqp_.setup(&solver_, &P, zeros_.data(), &A, lo0_.data(), hi0_.data(), m, n, &s);
  if (err) throw std::runtime_error("osqp_setup failed with code " + std::to_string(err));
}

void TorqueQP::reset() {
  fallbacks = solves = skipped = inaccurates = active_set_solves = 0;
  have_ldlt_ = false;
  have_last_qdd_ = false;
  have_tau_prev_ = false;
  last_side_.setZero();
  // OSQP as set up: its scaling is computed from the data of osqp_update_data_mat (the next step's
  // update unscales with it, so it must be the set-up's), ρ (adapted along the history) back to
  // the settings' with the factorisation made with it, x = y = z = 0
  osqp_.update_data_vec(solver_, zeros_.data(), lo0_.data(), hi0_.data());
  osqp_.update_data_mat(solver_, ones_.data(), nullptr, static_cast<OSQPInt>(Px_.size()), ones_.data(), nullptr,
                        static_cast<OSQPInt>(Ax_.size()));
  osqp_.update_rho(solver_, rho0_);
  osqp_.warm_start(solver_, zeros_.data(), zeros_.data());
}

// this step's rows into At_, l_, u_: of the torque-type (ROWS_MASS) constraints when tau_rows,
// else of the others; false when one had a non-finite input
bool TorqueQP::constraint_rows(const QPInput& in, bool tau_rows) {
  const QPState s{in.M, in.h, in.J, in.q, in.v, tau_prev_.data()};
  if (tau_rows) tau_rows_made_ = true;
  else mass_rows_ = tau_rows_made_ = false;
  for (size_t c = 0; c < cons_.size(); ++c) {
    if ((kind_[c] == ROWS_MASS) != tau_rows) continue;
    const int r0 = row0_[c], k = nrows_[c];
    if (!cons_[c]->update(s, At_.middleCols(r0, k), l_.data() + r0, u_.data() + r0)) return false;
  }
  return true;
}

void TorqueQP::last_bounds(Vec& lower, Vec& upper) const {
  lower = l_;
  upper = u_;
  if (tau_rows_made_) return;
  for (size_t c = 0; c < cons_.size(); ++c)
    if (kind_[c] == ROWS_MASS) {
      lower.segment(row0_[c], nrows_[c]).setConstant(NaN);
      upper.segment(row0_[c], nrows_[c]).setConstant(NaN);
    }
}

// the ROWS_MASS rows' Aᵀ = M of this step into At_ (once a step, before a solve reads At_)
void TorqueQP::mass_rows() {
  if (mass_rows_) return;
  for (size_t c = 0; c < cons_.size(); ++c)
    if (cons_[c]->rows_kind() == ROWS_MASS) At_.middleCols(row0_[c], cons_[c]->rows()) = in_->M;
  mass_rows_ = true;
}

void TorqueQP::result(const Vec& tau, const Vec& qdd, int status, int osqp_status, long iters, double dt_s,
                      bool fallback, const Vec& excess_or_tau, bool excess_mode, bool have_side) {
  const Layout& L = lay_;
  double* o = out_;
  const int n = n_;
  // n doubles from src to dst: a copy of fixed size for the arm's n = 7 (inlined), else memcpy
  auto copy = [n](double* dst, const double* src) {
    if (n == 7) std::memcpy(dst, src, 7 * sizeof(double));
    else std::memcpy(dst, src, static_cast<std::size_t>(n) * sizeof(double));
  };
  copy(tau_prev_.data(), tau.data());  // the torque-rate rows' τ_prev of the next step (n, sized once)
  have_tau_prev_ = true;
  copy(o + L.tau, tau.data());
  copy(o + L.qdd, qdd.data());
  double* act = o + L.active;  // plain pointers: the loops vectorise
  const double *t = tau.data(), *e = excess_or_tau.data(), *tol = act_tol_.data(), *lim = tau_lim_.data();
  if (excess_mode) {
    for (int i = 0; i < n; ++i) act[i] = e[i] >= tol[i] ? 1.0 : 0.0;
  } else {
    for (int i = 0; i < n; ++i) act[i] = std::abs(t[i]) >= lim[i] * (1 - 1e-6) ? 1.0 : 0.0;
  }
  double* os = o + L.scalars;
  os[S_STATUS] = status;
  os[S_OSQP_STATUS] = osqp_status;
  os[S_ITERATIONS] = static_cast<double>(iters);
  os[S_SOLVE_TIME] = dt_s;
  os[S_FALLBACK] = fallback ? 1.0 : 0.0;
  // QPResult.active_constraints: the constraints with a row in the refined active set
  for (const int slot : slot_) os[slot] = 0.0;
  if (!have_side) return;
  for (size_t c = 0; c < cons_.size(); ++c) {
    for (int r = row0_[c]; r < row0_[c] + nrows_[c]; ++r)
      if (side_[r] != 0.0) os[slot_[c]] = 1.0;
  }
}

namespace {
// max over k rows of max(l − y, y − u) ≤ FEAS_TOL, y = A q̈ (Constraint::feasible's test)
bool rows_met(const double* y, const double* l, const double* u, int k) {
  for (int r = 0; r < k; ++r)
    if (!(std::max(l[r] - y[r], y[r] - u[r]) <= FEAS_TOL)) return false;
  return true;
}
}  // namespace

// TorqueQP._unconstrained: the closed form if feasible (the torque check, then every constraint)
bool TorqueQP::unconstrained(long iters, double dt_s) {
  if (n_ == 7) return have_avx2() ? unconstrained_avx2<7>(iters, dt_s) : unconstrained_n<7>(iters, dt_s);
  return n_ == 6 ? unconstrained_n<6>(iters, dt_s) : unconstrained_n<0>(iters, dt_s);
}

void TorqueQP::closed_form() {
  if (n_ == 7) have_avx2() ? closed_form_avx2<7>() : closed_form_n<7>();
  else n_ == 6 ? closed_form_n<6>() : closed_form_n<0>();
}

template <int N>
DQT_AVX2 void TorqueQP::closed_form_avx2() {
  closed_form_n<N>();
}

// the unconstrained optimum x0 = −P⁻¹p by P's LDLᵀ factor (ldlL_, ldlDinv_; made once a step:
// ldlt_ok_ false when P is not positive definite), for n = N (N > 0: fixed trip counts) or the
// run-time n (N = 0)
template <int N>
void TorqueQP::closed_form_n() {
  const int n = N > 0 ? N : n_;
  double* x = x0_.data();
  for (int i = 0; i < n; ++i) x[i] = -p_[i];
  ldlt_ok_ = ldlt<N>(P_.data(), n, n, ldlL_, ldlDinv_, x);
  have_ldlt_ = true;
  have_cholP_ = false;
  if (ldlt_ok_) ldlt_backward<N>(ldlL_, ldlDinv_, n, x);
  have_x0_ = ldlt_ok_;
}

// unconstrained for n = N (N > 0: fixed trip counts) or the run-time n (N = 0): q̈ = x0 (the
// active-set solve starts there too), τ = M q̈ + h, the torque check without tolerance (which
// implies the torque limits' rows), then every other constraint: the ROWS_MASS ones by their
// tau_feasible(τ) (their rows not made yet), the ROWS_IDENTITY rows on q̈, the others by their
// feasible()
template <int N>
bool TorqueQP::unconstrained_n(long iters, double dt_s) {
  const int n = N > 0 ? N : n_;
  if (!have_ldlt_) closed_form_n<N>();
  if (!ldlt_ok_) return false;
  double* x = xr_.data();
  for (int i = 0; i < n; ++i) x[i] = x0_[i];
  const double* M = in_->M.data();
  const double* h = in_->h.data();
  double mx[NMAX];  // M q̈, a local sum (no aliasing with M: the loop over i vectorises)
  for (int i = 0; i < n; ++i) mx[i] = M[i + n * (n - 1)] * x[n - 1];
  for (int j = n - 2; j >= 0; --j)  // x_0, the backward solve's last, last
    for (int i = 0; i < n; ++i) mx[i] += M[i + n * j] * x[j];
  bool within = true;  // |τ_i| ≤ τ_max,i for every i (false on a NaN)
  for (int i = 0; i < n; ++i) {
    tau_[i] = mx[i] + h[i];
    excess_[i] = std::abs(tau_[i]) - tau_lim_[i];
    within &= excess_[i] <= 0.0;
  }
  if (!within) return false;
  // cons_[0] is the TorqueLimits of tau_lim_ (the constructor): its test, |τ| ≤ τ_max to
  // FEAS_TOL, is implied by the one above, so the constraints' tests start after it
  const QPState s{in_->M, in_->h, in_->J, in_->q, in_->v, tau_prev_.data()};
  for (size_t c = 1; c < cons_.size(); ++c) {
    const int r0 = row0_[c], k = nrows_[c], kind = kind_[c];
    const bool ok = kind == ROWS_MASS ? cons_[c]->tau_feasible(s, tau_.data())
                    : kind == ROWS_IDENTITY
                        ? rows_met(x, l_.data() + r0, u_.data() + r0, k)
                        : cons_[c]->feasible(xr_, At_.middleCols(r0, k), l_.data() + r0, u_.data() + r0);
    if (!ok) return false;
  }
  result(tau_, xr_, ST_SOLVED, 0, iters, dt_s, false, excess_, true);
  return true;
}

template <int N>
DQT_AVX2 bool TorqueQP::unconstrained_avx2(long iters, double dt_s) {
  return unconstrained_n<N>(iters, dt_s);
}

// Cholesky solve A x = b (LAPACK dposv's rule: false when A is not positive definite), in plain
// loops over a factor of fixed capacity L (Eigen's LLT of a dynamic 7 × 7 cost 0.2 µs here in
// block bookkeeping); b must not alias x
template <typename VecT>
bool TorqueQP::dposv(const Mat& A, const VecT& b, Vec& x, double* L) {
  if (!chol(A.data(), static_cast<int>(A.rows()), n_, L)) return false;
  x = b;
  chol_forward(L, n_, x.data());
  chol_backward(L, n_, x.data());
  return true;
}

// max over rows of max(l − A x, A x − u)
double TorqueQP::violation(const Vec& xr) {
  Axv_.noalias() = At_.transpose() * xr;
  double w = -INF;
  for (int i = 0; i < m_; ++i) w = std::max(w, std::max(l_[i] - Axv_[i], Axv_[i] - u_[i]));
  return w;
}

// torque_qp._active_guess: OSQP's active set from its multipliers into side_
void TorqueQP::active_guess(const Vec& y) {
  const int m2 = m_;
  double aymax = 0.0;
  for (int i = 0; i < m2; ++i) aymax = std::max(aymax, std::abs(y[i]));
  const double thr = 1e-9 * std::max(1.0, aymax);
  for (int i = 0; i < m2; ++i) {
    const double s = y[i] > 0.0 ? 1.0 : (y[i] < 0.0 ? -1.0 : (std::isnan(y[i]) ? NaN : 0.0));
    side_[i] = std::abs(y[i]) <= thr ? 0.0 : s;
  }
}


// TorqueQP._refine: exact solution on OSQP's active set; true with xr_ when accepted
bool TorqueQP::refine(const Vec& y) {
  if (y.squaredNorm() <= 1e-24) {
    if (dposv(P_, -p_, xr_, chol_) && violation(xr_) <= FEAS_TOL) {
      side_.setZero();  // no active row
      return true;
    }
  }
  active_guess(y);
  return refine_loop(REFINE_ITERS);
}

// the multipliers ν of the m held rows act_ signed by their side (≥ 0 at the optimum): the
// index of the most negative, its value into nu_min, the largest |ν side| into nu_absmax
int TorqueQP::worst_multiplier(const double* nu, int m, double& nu_min, double& nu_absmax) const {
  int worst = -1;
  for (int c = 0; c < m; ++c) {
    const double s = nu[c] * side_[act_[c]];
    if (s < nu_min) {
      nu_min = s;
      worst = c;
    }
    nu_absmax = std::max(nu_absmax, std::abs(s));
  }
  return worst;
}

// Axv_ = A xr_ and the row of the largest violation max(l − A x, A x − u) into wmax (np.argmax:
// the first largest)
int TorqueQP::most_violated(double& wmax) {
  Axv_.noalias() = At_.transpose() * xr_;
  wmax = -INF;
  int wi = 0;
  for (int i = 0; i < m_; ++i) {
    const double w = std::max(l_[i] - Axv_[i], Axv_[i] - u_[i]);
    if (i == 0 || w > wmax) {
      wmax = w;
      wi = i;
    }
  }
  return wi;
}

// the primal active-set iteration from side_: the KKT point of the active rows, then drop the
// row of the most negative multiplier or add the most violated row; true with xr_ at a KKT point
// (every multiplier >= 0, every row met to FEAS_TOL: the optimum of the strictly convex QP)
bool TorqueQP::refine_loop(int iters) {
  const int n = n_;
  const int m2 = m_;
  for (int it = 0; it < iters; ++it) {
    int m = 0;
    for (int i = 0; i < m2; ++i)
      if (side_[i] != 0.0) act_[m++] = i;
    if (m > n) return false;
    bool have_nu = false;
    int worst_nu_i = -1;
    double nu_min = INF, nu_absmax = 0.0;
    if (m == 0) {
      if (!dposv(P_, -p_, xr_, chol_)) return false;
    } else {
      K_.resize(n + m, n + m);
      K_.topLeftCorner(n, n) = P_;
      rhs_.resize(n + m);
      rhs_.head(n) = -p_;
      for (int c = 0; c < m; ++c) {
        const int r = act_[c];
        for (int j = 0; j < n; ++j) {
          K_(j, n + c) = At_(j, r);
          K_(n + c, j) = At_(j, r);
        }
        rhs_[n + c] = side_[r] > 0 ? u_[r] : l_[r];
      }
      K_.bottomRightCorner(m, m).setZero();
      lu_.compute(K_);
      // LAPACK dgesv reports an exactly singular U
      const auto& LU = lu_.matrixLU();
      for (int i = 0; i < n + m; ++i)
        if (LU(i, i) == 0.0) return false;
      sol_ = lu_.solve(rhs_);
      xr_ = sol_.head(n);
      have_nu = true;
      worst_nu_i = worst_multiplier(sol_.data() + n, m, nu_min, nu_absmax);
    }
    double wmax = 0.0;
    const int wi = most_violated(wmax);
    if (have_nu && nu_min < -1e-9 * (1.0 + nu_absmax)) {
      side_[act_[worst_nu_i]] = 0.0;
    } else if (wmax > FEAS_TOL) {
      const double hi_v = Axv_[wi] - u_[wi], lo_v = l_[wi] - Axv_[wi];
      side_[wi] = hi_v > lo_v ? 1.0 : -1.0;
    } else {
      return true;
    }
  }
  return false;
}


// TorqueQP._finish
void TorqueQP::finish(const Vec& qdd_in, int status, long iters, double dt_s, int osqp_status, bool have_side) {
  const int n = n_;
  qdd_ = qdd_in;
  tau_.noalias() = in_->M * qdd_;
  tau_ += in_->h;
  double worst = -INF, rel = -INF;
  bool nan = false;
  for (int i = 0; i < n; ++i) {
    excess_[i] = std::abs(tau_[i]) - tau_lim_[i];
    if (std::isnan(excess_[i])) nan = true;
    worst = std::max(worst, excess_[i]);
    rel = std::max(rel, excess_[i] / tau_lim_[i]);
  }
  if (nan) worst = NaN;
  if (!(worst <= 0.0)) {
    if (!std::isfinite(worst) || rel > TAU_VIOLATION_TOL) {
      fallback(status == ST_SOLVED       ? ST_FB_TORQUE_SOLVED
               : status == ST_SOLVED_REFINED ? ST_FB_TORQUE_REFINED
                                         : ST_FB_TORQUE_INACCURATE,
               osqp_status, iters, dt_s);
      return;
    }
    for (int i = 0; i < n; ++i) tau_[i] = std::min(std::max(tau_[i], -tau_lim_[i]), tau_lim_[i]);
    rate_clip(tau_);
    dposv(in_->M, tau_ - in_->h, qdd_, chol_);
  } else if (rate_clip(tau_)) {  // OSQP's unverified answer may miss a rate row by its tolerance
    dposv(in_->M, tau_ - in_->h, qdd_, chol_);
  }
  result(tau_, qdd_, status, osqp_status, iters, dt_s, false, excess_, true, have_side);
}


// TorqueQP._fallback: the safe torque clip(h − c M v)
void TorqueQP::fallback(int status, int osqp_status, long iters, double dt_s) {
  const int n = n_;
  ++fallbacks;
  Eigen::Map<const Vec> vm(in_->v, n);
  Mv_.noalias() = in_->M * vm;
  tau_ = in_->h - damp_ * Mv_;
  if (!tau_.allFinite()) {
    robot_.gravity(in_->q, tau_);
  }
  for (int i = 0; i < n; ++i) tau_[i] = std::min(std::max(tau_[i], -tau_lim_[i]), tau_lim_[i]);
  if (!tau_.allFinite()) tau_.setZero();
  rate_clip(tau_);  // no torque beyond the torque or the torque-rate limits reaches the arm
  lu_n_.compute(in_->M);
  bool singular = false;
  for (int i = 0; i < n; ++i)
    if (lu_n_.matrixLU()(i, i) == 0.0 || !std::isfinite(lu_n_.matrixLU()(i, i))) singular = true;
  if (singular) qdd_.setConstant(NaN);
  else qdd_ = lu_n_.solve(tau_ - in_->h);
  osqp_.warm_start(solver_, zeros_.data(), zeros_.data());
  result(tau_, qdd_, status, osqp_status, iters, dt_s, true, tau_, false);
}

// the torque-rate box: τ into [max(−τ_max, τ_prev − τ̇_max Δt), min(τ_max, τ_prev + τ̇_max Δt)]
// (never empty: |τ_prev| ≤ τ_max); nothing without torque-rate rows or a finite τ_prev. True
// when an entry moved.
bool TorqueQP::rate_clip(Vec& tau) const {
  if (!rate_step_.size() || !tau_prev_.allFinite()) return false;
  bool moved = false;
  for (int i = 0; i < n_; ++i) {
    const double lo = std::max(-tau_lim_[i], tau_prev_[i] - rate_step_[i]);
    const double hi = std::min(tau_lim_[i], tau_prev_[i] + rate_step_[i]);
    const double c = std::min(std::max(tau[i], lo), hi);
    moved = moved || c != tau[i];
    tau[i] = c;
  }
  return moved;
}

// TorqueQP.solve (solver "osqp")
void TorqueQP::solve(const QPInput& in) {
  in_ = &in;
  ++solves;
  have_x0_ = false;
  have_ldlt_ = false;
  have_cholP_ = false;
  if (!have_tau_prev_ && rate_step_.size()) {  // the first step: the gravity torque an arm at rest holds
    robot_.gravity(in.q, tau_prev_);
    for (int i = 0; i < n_; ++i) tau_prev_[i] = std::min(std::max(tau_prev_[i], -tau_lim_[i]), tau_lim_[i]);
    have_tau_prev_ = true;
  }
  if (!qp_data(in)) {
    fallback(ST_FB_NONFINITE, 0, 0, 0.0);
    return;
  }
  // the closed form first when it will be asked for: the dependency chain of its 7 × 7 solve
  // then runs while the rows (which do not depend on it) are computed
  if (unconstrained_first_ || active_set_) closed_form();
  // finite data, rows not usable (torque_qp.py _rows_ok): the fallback; the torque-type rows
  // only after a closed form that does not meet them (it tests τ against their bounds)
  if (!constraint_rows(in, false)) {
    fallback(ST_FB_BAD_ROWS, 0, 0, 0.0);
    return;
  }
  if (unconstrained_first_) {
    if (unconstrained(0, 0.0)) {
      ++skipped;
      last_qdd_ = xr_;
      have_last_qdd_ = true;
      return;
    }
  }
  if (!constraint_rows(in, true)) {
    fallback(ST_FB_BAD_ROWS, 0, 0, 0.0);
    return;
  }
  mass_rows();  // the solves below read At_
  if (active_set_ && active_set_solve()) return;
  osqp_solve();
}

// OSQP's update + warm-started solve, then the refinement, the torque check or the fallback
void TorqueQP::osqp_solve() {
  const int n = n_, m = m_;
  int c = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i <= j; ++i) Px_[c++] = P_(i, j);
  for (int j = 0; j < n; ++j)
    for (int r = 0; r < m; ++r) Ax_[static_cast<size_t>(j) * m + r] = At_(j, r);
  const auto t0 = std::chrono::steady_clock::now();
  if (have_last_qdd_) {
    osqp_.warm_start(solver_, last_qdd_.data(), zeros_.data());
    have_last_qdd_ = false;
  }
  osqp_.update_data_vec(solver_, p_.data(), l_.data(), u_.data());
  osqp_.update_data_mat(solver_, Px_.data(), nullptr, static_cast<OSQPInt>(Px_.size()), Ax_.data(), nullptr,
                        static_cast<OSQPInt>(Ax_.size()));
  osqp_.solve(solver_);
  const double dt_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const int sv = static_cast<int>(solver_->info->status_val);
  const long iters = static_cast<long>(solver_->info->iter);
  x_osqp_ = Eigen::Map<const Vec>(solver_->solution->x, n);
  y_osqp_ = Eigen::Map<const Vec>(solver_->solution->y, m);
  if (sv == OSQP_SOLVED) {
    if (y_osqp_.squaredNorm() <= 1e-24) {
      if (unconstrained(iters, dt_s)) return;
    }
    if (refine(y_osqp_)) {
      last_side_ = side_;
      finish(xr_, ST_SOLVED, iters, dt_s, sv, true);
    } else {  // OSQP's answer, unverified: status "inaccurate", active set from y
      active_guess(y_osqp_);
      const long fb = fallbacks;
      finish(x_osqp_, ST_INACCURATE, iters, dt_s, sv, true);
      if (fallbacks == fb) ++inaccurates;
    }
    return;
  }
  if (sv == OSQP_SOLVED_INACCURATE || sv == OSQP_MAX_ITER_REACHED) {
    if (refine(y_osqp_)) {
      last_side_ = side_;
      finish(xr_, ST_SOLVED_REFINED, iters, dt_s, sv, true);
      return;
    }
  }
  fallback(ST_FB_OSQP, sv, iters, dt_s);
}

}  // namespace dqt
