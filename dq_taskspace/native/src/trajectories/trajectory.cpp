// The Cartesian references (trajectory.hpp), the formulas of trajectories/trajectory.py.
#include "trajectories/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "geometry/dualquat.hpp"

namespace dqt {

namespace {
// sin x and cos x of the tilt's half angles, |α/2| ≤ |A|/2 and |β/2| ≤ |A| with |A| ≤ π: for
// |x| ≤ 1e5, x = k π/2 + r with |r| ≤ π/4, π/2 in two parts (r then within about 1e-26 of the
// exact remainder), fdlibm's kernels __kernel_sin and __kernel_cos on r (each under 1 ulp) and
// the quadrant k: within 1 ulp of libm's sin and cos, or about 1e-26 where the result is near 0
// (x near a multiple of π/2: one reduction step, not fdlibm's three), and +0 for sin(−0)
// (tests/unit/test_native.py, the tilted references against the Python path's); at a fraction
// of the cost of two calls. Any other x (larger, ∞, NaN): libm's.
inline void sincos_small(double x, double& s, double& c) {
  if (!(std::abs(x) <= 1e5)) {
    s = std::sin(x);
    c = std::cos(x);
    return;
  }
  constexpr double two_over_pi = 6.36619772367581382433e-01;
  constexpr double pio2_hi = 1.57079632673412561417e+00;  // π/2's first 33 bits
  constexpr double pio2_lo = 6.07710050650619224932e-11;  // π/2 − pio2_hi
  constexpr double shifter = 6755399441055744.0;  // 1.5 · 2⁵²: adding it rounds to an integer
  const double k = (x * two_over_pi + shifter) - shifter;  // the nearest integer (no libm call)
  const double r = (x - k * pio2_hi) - k * pio2_lo;
  const double z = r * r;
  const double sr = r + r * z * (-1.66666666666666324348e-01 +
                                 z * (8.33333333332248946124e-03 +
                                      z * (-1.98412698298579493134e-04 +
                                           z * (2.75573137070700676789e-06 +
                                                z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))));
  const double cz = z * z * (4.16666666666666019037e-02 +
                             z * (-1.38888888888741095749e-03 +
                                  z * (2.48015872894767294178e-05 +
                                       z * (-2.75573143513906633035e-07 +
                                            z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));
  const double hz = 0.5 * z, w = 1.0 - hz;
  const double cr = w + (((1.0 - w) - hz) + cz);
  const int q = static_cast<int>(k) & 3;  // the quadrant (two's complement: −1 → 3, −2 → 2)
  s = q == 0 ? sr : q == 1 ? cr : q == 2 ? -sr : -cr;
  c = q == 0 ? cr : q == 1 ? -sr : q == 2 ? -cr : sr;
}
}  // namespace

// _warp: time warp g with speed ramped 0 -> 1 (minimum jerk) over ramp
void Trajectory::warp(double t, double ramp, double& g, double& gd, double& gdd) {
  if (ramp == 0.0) {
    g = t;
    gd = 1.0;
    gdd = 0.0;
    return;
  }
  if (t <= 0.0) {
    g = gd = gdd = 0.0;
    return;
  }
  if (t >= ramp) {
    g = t - 0.5 * ramp;
    gd = 1.0;
    gdd = 0.0;
    return;
  }
  const double u = t / ramp, u2 = u * u;
  g = ramp * u2 * u2 * (2.5 + u * (-3.0 + u));
  gd = u2 * u * (10.0 + u * (-15.0 + 6.0 * u));
  gdd = 30.0 * u2 * (1.0 - u) * (1.0 - u) / ramp;
}

void Trajectory::time(double t, double& g, double& gd, double& gdd) const {
  if (t <= stop - ramp) {
    warp(t, ramp, g, gd, gdd);
    return;
  }
  if (t >= stop) {
    g = stop - ramp;
    gd = gdd = 0.0;
    return;
  }
  warp(stop - t, ramp, g, gd, gdd);
  g = stop - ramp - g;
  gdd = -gdd;
}

void Trajectory::eval(double t, double* x8, double* tw, double* dtw) const {
  if (kind == TRAJ_CONST) {  // rigid_body.constant_reference: the pose xs at rest
    std::memcpy(x8, xs, 8 * sizeof(double));
    for (int i = 0; i < 6; ++i) tw[i] = dtw[i] = 0.0;
    return;
  }
  if (kind == TRAJ_JOINT) {  // JointPath.__call__: FK of the path, sign from the table
    joint_path_eval(path, *fk, xref, n_ref, t, x8, tw, dtw);
    return;
  }
  if (kind == TRAJ_SOURCE) {
    source->eval(t, x8, tw, dtw);
    return;
  }
  if (kind == TRAJ_POSE) {
    eval_pose(t, x8, tw, dtw);
    return;
  }
  double g, gd, gdd;
  if (kind == TRAJ_LINE) warp(t, ramp, g, gd, gdd);
  else time(t, g, gd, gdd);
  if (kind == TRAJ_LINE) {
    eval_line(g, gd, gdd, x8, tw, dtw);
    return;
  }
  eval_planar(g, gd, gdd, x8, tw, dtw);
}

// a pose: held (no ramp), or reached from xs along the screw ξ with a minimum-jerk s(t)
void Trajectory::eval_pose(double t, double* x8, double* tw, double* dtw) const {
  const double* src = nullptr;
  if (ramp == 0.0) {
    src = xt;
  } else {
    const double u_ = t / ramp;
    if (u_ <= 0.0) src = xs;
    else if (u_ >= 1.0) src = xend;
    if (!src) {
      const double u2 = u_ * u_;
      const double s = u2 * u_ * (10.0 + u_ * (-15.0 + 6.0 * u_));
      const double ds = 30.0 * u2 * (1.0 - u_) * (1.0 - u_) / ramp;
      const double dds = 60.0 * u_ * (1.0 + u_ * (-3.0 + 2.0 * u_)) / (ramp * ramp);
      double sxi[6], e[8];
      for (int i = 0; i < 6; ++i) sxi[i] = s * xi[i];
      traj_exp_screw(sxi, e);
      dq_mul(xs, e, x8);
      for (int i = 0; i < 6; ++i) {
        tw[i] = ds * xi[i];
        dtw[i] = dds * xi[i];
      }
      return;
    }
  }
  std::memcpy(x8, src, 8 * sizeof(double));
  std::fill(tw, tw + 6, 0.0);
  std::fill(dtw, dtw + 6, 0.0);
}

void Trajectory::eval_line(double g, double gd, double gdd, double* x8, double* tw, double* dtw) const {
  const double p[3] = {t0[0] + u[0] * g, t0[1] + u[1] * g, t0[2] + u[2] * g};
  pose8(q, p, x8);
  tw[0] = tw[1] = tw[2] = 0.0;
  dtw[0] = dtw[1] = dtw[2] = 0.0;
  for (int i = 0; i < 3; ++i) {
    tw[3 + i] = ub[i] * gd;
    dtw[3 + i] = ub[i] * gdd;
  }
}

// planar: circle or figure eight in the plane (e1, e2) of radius r, the tool tilted by tilt; in
// two copies, the baseline's and AVX2's (common.hpp: the same results bit for bit)
void Trajectory::eval_planar(double g, double gd, double gdd, double* x8, double* tw, double* dtw) const {
  if (have_avx2()) planar_avx2(g, gd, gdd, x8, tw, dtw);
  else planar(g, gd, gdd, x8, tw, dtw);
}

DQT_AVX2 void Trajectory::planar_avx2(double g, double gd, double gdd, double* x8, double* tw, double* dtw) const {
  planar(g, gd, gdd, x8, tw, dtw);
}

void Trajectory::planar(double g, double gd, double gdd, double* x8, double* tw, double* dtw) const {
  const double th = w0 * g, thd = w0 * gd, thdd = w0 * gdd;
  const double sn = std::sin(th), cs = std::cos(th);  // both shapes' and the tilt's
  double a, b, da, db, dda, ddb;
  if (kind == TRAJ_CIRCLE) {
    const double c = cs, s = sn;
    a = c - 1.0;
    b = s;
    da = -s;
    db = c;
    dda = -c;
    ddb = -s;
  } else {
    const double s = sn, c = cs;
    const double s2 = std::sin(2.0 * th), c2 = std::cos(2.0 * th);
    a = s;
    b = 0.5 * s2;
    da = c;
    db = c2;
    dda = -s;
    ddb = -2.0 * s2;
  }
  const double va = da * thd, vb = db * thd;
  const double aa = dda * thd * thd + da * thdd;
  const double ab = ddb * thd * thd + db * thdd;
  double pos[3], vel[3], acc[3];
  for (int i = 0; i < 3; ++i) {
    pos[i] = t0[i] + r * (a * e1[i] + b * e2[i]);
    vel[i] = r * (va * e1[i] + vb * e2[i]);
    acc[i] = r * (aa * e1[i] + ab * e2[i]);
  }
  const double A = tilt;
  const double al = A * sn, be = A * (1.0 - cs);
  const double ald = A * cs * thd;
  const double bed = A * sn * thd;
  const double aldd = A * (cs * thdd - sn * thd * thd);
  const double bedd = A * (sn * thdd + cs * thd * thd);
  double ca, sa, cb, sb;
  sincos_small(0.5 * al, sa, ca);
  sincos_small(0.5 * be, sb, cb);
  const double rq[4] = {ca * cb, sa * cb, -sa * sb, ca * sb};
  double qd[4];
  qmul(q, rq, qd);
  const double cB = 1.0 - 2.0 * sb * sb, sB = 2.0 * sb * cb;  // cos β, sin β from β/2's (one sin/cos pair fewer)
  const double om[3] = {ald * cB, -ald * sB, bed};
  const double dom[3] = {aldd * cB - ald * bed * sB, -aldd * sB - ald * bed * cB, bedd};
  double v[3], ra[3], wv[3];
  rot_t(qd, vel, v);
  rot_t(qd, acc, ra);
  cross(om, v, wv);
  pose8(qd, pos, x8);
  for (int i = 0; i < 3; ++i) {
    tw[i] = om[i];
    tw[3 + i] = v[i];
    dtw[i] = dom[i];
    dtw[3 + i] = ra[i] - wv[i];
  }
}

}  // namespace dqt
