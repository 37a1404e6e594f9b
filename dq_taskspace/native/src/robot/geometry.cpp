// Pinocchio and coal calls of the whole-arm rows: see geometry.hpp.
#include "robot/geometry.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <coal/collision_data.h>
#include <coal/distance.h>
#include <coal/shape/convex.h>
#include <coal/shape/geometric_shapes.h>
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>

namespace dqt {

namespace {
using V3 = Eigen::Vector3d;
constexpr double TIE = 1e-12;  // [m] ties of the look-ahead choice go to the first candidate
constexpr double PARALLEL = 0.99;  // two rows of a pair this parallel are one (whole_arm.py)

std::shared_ptr<coal::Convex<coal::Triangle>> make_hull(const std::vector<double>& pts, const std::vector<int>& tri,
                                                        const char* what) {
  if (pts.size() < 12 || pts.size() % 3 != 0 || tri.empty() || tri.size() % 3 != 0)
    throw std::invalid_argument(std::string(what) + ": a hull needs >= 4 points and triangles");
  const unsigned np = static_cast<unsigned>(pts.size() / 3), nt = static_cast<unsigned>(tri.size() / 3);
  auto P = std::make_shared<std::vector<coal::Vec3s>>(np);
  for (unsigned i = 0; i < np; ++i) (*P)[i] = coal::Vec3s(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]);
  auto T = std::make_shared<std::vector<coal::Triangle>>(nt);
  for (unsigned i = 0; i < nt; ++i) {
    for (int c = 0; c < 3; ++c)
      if (tri[3 * i + c] < 0 || tri[3 * i + c] >= static_cast<int>(np))
        throw std::invalid_argument(std::string(what) + ": triangle index out of range");
    (*T)[i] = coal::Triangle(static_cast<coal::Triangle::index_type>(tri[3 * i]),
                             static_cast<coal::Triangle::index_type>(tri[3 * i + 1]),
                             static_cast<coal::Triangle::index_type>(tri[3 * i + 2]));
  }
  return std::make_shared<coal::Convex<coal::Triangle>>(P, np, T, nt);
}

double box_point_distance(const double* c, const double* size, const V3& p) {
  double s = 0.0, inside = -INF;
  for (int i = 0; i < 3; ++i) {
    const double o = std::abs(p[i] - c[i]) - 0.5 * size[i];
    if (o > 0) s += o * o;
    inside = std::max(inside, o);
  }
  return s > 0 ? std::sqrt(s) : inside;
}

double segment_point_distance(const V3& a, const V3& b, const V3& p) {
  const V3 ab = b - a;
  const double L2 = ab.squaredNorm();
  const double t = L2 > 0 ? std::min(1.0, std::max(0.0, (p - a).dot(ab) / L2)) : 0.0;
  return (p - (a + t * ab)).norm();
}
}  // namespace

struct ArmGeometry::Impl {
  pinocchio::Model model;
  pinocchio::Data data;
  Eigen::VectorXd zero;
  WholeArmConfig cfg;
  std::vector<std::shared_ptr<coal::CollisionGeometry>> hulls, obstacles;
  std::vector<coal::Transform3s> obstacle_tf;
  std::vector<V3> ob_center;           // obstacle bounding-sphere centre (convex)
  std::vector<double> ob_radius;
  std::vector<coal::Transform3s> body_tf;  // this step's body placements
  std::vector<V3> body_center;             // this step's bounding-sphere centres
  std::vector<Eigen::Matrix<double, 6, Eigen::Dynamic>> Jj;  // LWA joint Jacobians
  std::vector<V3> vel, wvel, acc, wacc;    // LOCAL joint velocity / spatial acceleration
  coal::DistanceRequest req;
  coal::DistanceResult res;

  // world velocity and classical acceleration of the point p (base frame) fixed to joint j
  void point_motion(int j, const V3& p, V3& pv, V3& pa) const {
    if (j == 0) {
      pv.setZero();
      pa.setZero();
      return;
    }
    const pinocchio::SE3& T = data.oMi[j];
    const V3 r = T.rotation().transpose() * (p - T.translation());
    const V3 vp = vel[j] + wvel[j].cross(r);
    pv = T.rotation() * vp;
    pa = T.rotation() * (acc[j] + wacc[j].cross(r) + wvel[j].cross(vp));
  }
  // the turn term min(0, c_a, c_b) (whole_arm.py _turn): c_F = 2 (ω_F × n)·(V_b(P) − V_a(P))
  // + s |ω_F × n|², the separating plane turning with body F (F = a: P = q_b; F = b: P = q_a)
  double turn(const GeomPair& p, const V3& qa, const V3& qb, const V3& n, double s) const {
    const int ja = cfg.bodies[p.a].joint, jb = p.self ? cfg.bodies[p.b].joint : 0;
    double out = 0.0;
    for (int f = 0; f < (p.self ? 2 : 1); ++f) {
      const int jf = f == 0 ? ja : jb;
      if (jf == 0) continue;
      const V3& P = f == 0 ? qb : qa;
      const V3 w = data.oMi[jf].rotation() * wvel[jf];
      V3 va, vb, acc;
      point_motion(ja, P, va, acc);
      point_motion(jb, P, vb, acc);
      const V3 wn = w.cross(n);
      out = std::min(out, 2.0 * wn.dot(vb - va) + s * wn.squaredNorm());
    }
    return out;
  }
  // a += s · n·J_p (the point p fixed to joint j)
  void add_row(int j, const V3& p, const V3& n, double s, double* a) const {
    if (j == 0) return;
    const V3 rn = (p - data.oMi[j].translation()).cross(n);
    const auto& J = Jj[j];
    for (int c = 0; c < model.nv; ++c) a[c] += s * (n.dot(J.col(c).head<3>()) + rn.dot(J.col(c).tail<3>()));
  }
};

ArmGeometry::ArmGeometry(const WholeArmConfig& cfg) : impl_(new Impl) {
  Impl& I = *impl_;
  I.cfg = cfg;
  I.model.loadFromString(cfg.model);
  I.data = pinocchio::Data(I.model);
  I.zero = Eigen::VectorXd::Zero(I.model.nv);
  const int nj = static_cast<int>(I.model.njoints);
  I.Jj.assign(nj, Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, I.model.nv));
  I.vel.assign(nj, V3::Zero());
  I.wvel = I.acc = I.wacc = I.vel;
  for (const HullConfig& b : cfg.bodies) {
    if (b.joint < 0 || b.joint >= nj) throw std::invalid_argument("whole-arm body: joint index out of range");
    I.hulls.push_back(make_hull(b.points, b.triangles, "whole-arm body"));
  }
  I.body_tf.assign(cfg.bodies.size(), coal::Transform3s::Identity());
  I.body_center.assign(cfg.bodies.size(), V3::Zero());
  for (const GeomObstacle& o : cfg.obstacles) {
    coal::Transform3s tf = coal::Transform3s::Identity();
    V3 c = V3::Zero();
    double rad = INF;
    const V3 a(o.a[0], o.a[1], o.a[2]), b(o.b[0], o.b[1], o.b[2]);
    if (o.kind == GEOM_PLANE) {
      I.obstacles.push_back(std::make_shared<coal::Halfspace>(b, b.dot(a)));
    } else if (o.kind == GEOM_SPHERE) {
      I.obstacles.push_back(std::make_shared<coal::Sphere>(o.radius));
      tf.setTranslation(a);
    } else if (o.kind == GEOM_BOX) {
      I.obstacles.push_back(std::make_shared<coal::Box>(b[0], b[1], b[2]));
      tf.setTranslation(a);
    } else if (o.kind == GEOM_CAPSULE) {
      const V3 ab = b - a;
      I.obstacles.push_back(std::make_shared<coal::Capsule>(o.radius, ab.norm()));
      tf.setTranslation(0.5 * (a + b));
      tf.setRotation(Eigen::Quaterniond::FromTwoVectors(V3::UnitZ(), ab).toRotationMatrix());
    } else if (o.kind == GEOM_CONVEX) {
      I.obstacles.push_back(make_hull(o.points, o.triangles, "whole-arm obstacle"));
      const int np = static_cast<int>(o.points.size() / 3);
      for (int i = 0; i < np; ++i) c += V3(o.points[3 * i], o.points[3 * i + 1], o.points[3 * i + 2]);
      c /= np;
      rad = 0.0;
      for (int i = 0; i < np; ++i)
        rad = std::max(rad, (V3(o.points[3 * i], o.points[3 * i + 1], o.points[3 * i + 2]) - c).norm());
    } else {
      throw std::invalid_argument("whole-arm obstacle: unknown kind");
    }
    I.obstacle_tf.push_back(tf);
    I.ob_center.push_back(c);
    I.ob_radius.push_back(rad);
  }
  const int nb = static_cast<int>(cfg.bodies.size()), no = static_cast<int>(cfg.obstacles.size());
  for (const GeomPair& p : cfg.pairs) {
    if (p.a < 0 || p.a >= nb || p.b < 0 || p.b >= (p.self ? nb : no))
      throw std::invalid_argument("whole-arm pair: index out of range");
  }
  I.req.enable_signed_distance = true;
}

ArmGeometry::~ArmGeometry() = default;

int ArmGeometry::nv() const { return impl_->model.nv; }
int ArmGeometry::nq() const { return impl_->model.nq; }
int ArmGeometry::pairs() const { return static_cast<int>(impl_->cfg.pairs.size()); }

void ArmGeometry::update(const double* q, const double* v) {
  Impl& I = *impl_;
  const pinocchio::Model& m = I.model;
  pinocchio::Data& d = I.data;
  Eigen::Map<const Eigen::VectorXd> qm(q, m.nq), vm(v, m.nv);
  pinocchio::computeJointJacobians(m, d, qm);
  pinocchio::forwardKinematics(m, d, qm, vm, I.zero);
  for (int j = 1; j < static_cast<int>(m.njoints); ++j) {
    I.Jj[j].setZero();
    pinocchio::getJointJacobian(m, d, static_cast<pinocchio::JointIndex>(j), pinocchio::LOCAL_WORLD_ALIGNED, I.Jj[j]);
    I.vel[j] = d.v[j].linear();
    I.wvel[j] = d.v[j].angular();
    I.acc[j] = d.a[j].linear();
    I.wacc[j] = d.a[j].angular();
  }
  for (std::size_t i = 0; i < I.cfg.bodies.size(); ++i) {
    const HullConfig& b = I.cfg.bodies[i];
    const pinocchio::SE3& T = d.oMi[b.joint];
    I.body_tf[i] = coal::Transform3s(T.rotation(), T.translation());
    I.body_center[i] = T.rotation() * V3(b.center[0], b.center[1], b.center[2]) + T.translation();
  }
}

double ArmGeometry::lower_bound(int k) const {
  const Impl& I = *impl_;
  const GeomPair& p = I.cfg.pairs[k];
  const V3& c = I.body_center[p.a];
  const double ra = I.cfg.bodies[p.a].radius;
  if (p.self) return (c - I.body_center[p.b]).norm() - ra - I.cfg.bodies[p.b].radius;
  const GeomObstacle& o = I.cfg.obstacles[p.b];
  const V3 a(o.a[0], o.a[1], o.a[2]), b(o.b[0], o.b[1], o.b[2]);
  switch (o.kind) {
    case GEOM_PLANE: return b.dot(c - a) - ra;
    case GEOM_SPHERE: return (c - a).norm() - o.radius - ra;
    case GEOM_BOX: return box_point_distance(o.a, o.b, c) - ra;
    case GEOM_CAPSULE: return segment_point_distance(a, b, c) - o.radius - ra;
    default: return (c - I.ob_center[p.b]).norm() - I.ob_radius[p.b] - ra;
  }
}

void ArmGeometry::row(int k, double* a, double* a_look, PairRow& out) {
  Impl& I = *impl_;
  const GeomPair& p = I.cfg.pairs[k];
  const coal::CollisionGeometry* g2 = p.self ? I.hulls[p.b].get() : I.obstacles[p.b].get();
  const coal::Transform3s& tf2 = p.self ? I.body_tf[p.b] : I.obstacle_tf[p.b];
  I.res.clear();
  out.d = coal::distance(I.hulls[p.a].get(), I.body_tf[p.a], g2, tf2, I.req, I.res);
  const V3 pa = I.res.nearest_points[0], pb = I.res.nearest_points[1];
  V3 n = I.res.normal;
  const double nn = n.norm();
  if (nn > 0) n /= nn;
  for (int i = 0; i < 3; ++i) {
    out.pa[i] = pa[i];
    out.pb[i] = pb[i];
    out.n[i] = n[i];
  }
  const int ja = I.cfg.bodies[p.a].joint, jb = p.self ? I.cfg.bodies[p.b].joint : 0;
  V3 va, aa, vb, ab;
  I.point_motion(ja, pa, va, aa);
  I.point_motion(jb, pb, vb, ab);
  const double sdot = n.dot(vb - va);
  out.witness.s = out.d;
  out.witness.ddot = sdot;
  out.witness.drift = n.dot(ab - aa) + I.turn(p, pa, pb, n, out.d);
  for (int c = 0; c < I.model.nv; ++c) a[c] = 0.0;
  I.add_row(jb, pb, n, 1.0, a);
  I.add_row(ja, pa, n, -1.0, a);
  out.has_look = false;
  // the look-ahead against flat surfaces only (the planes, boxes, meshes' hulls, the other
  // body's hull): against a ball or a capsule a vertex's separating-plane distance is not its
  // distance (the surface curves away), so the witness row is the only one
  const int kind = p.self ? GEOM_CONVEX : I.cfg.obstacles[p.b].kind;
  const double tau = kind == GEOM_SPHERE || kind == GEOM_CAPSULE ? 0.0 : I.cfg.lookahead;
  if (!(tau > 0)) return;
  // s_v + τ ṡ_v is linear in the vertex w: for body a (joint j, origin o, velocity v_o, ω),
  // s_v = n·(p_b − w), ṡ_v = n·(V_b − v_o) − (w − o)·(n × ω); so the smallest is the hull's
  // support point in the direction n + τ (n × ω) (for body b: the signs flip)
  double best = out.d + tau * sdot;
  int side = 0;  // 1: a vertex of a, 2: a vertex of b predicts less than the witness
  V3 vbest = V3::Zero();
  auto scan = [&](int body, int j, double sign, int which) {
    const pinocchio::SE3& T = I.data.oMi[j];
    const V3 w = j == 0 ? V3::Zero() : V3(T.rotation() * I.wvel[j]);
    const V3 g = T.rotation().transpose() * (sign * (n + tau * n.cross(w)));  // maximise g·p
    const std::vector<double>& P = I.cfg.bodies[body].points;
    double top = -INF;
    for (std::size_t i = 0; i + 2 < P.size(); i += 3) top = std::max(top, g[0] * P[i] + g[1] * P[i + 1] + g[2] * P[i + 2]);
    std::size_t k = 0;  // the first vertex within TIE of the top (ties: a face parallel to n)
    while (k + 2 < P.size() && g[0] * P[k] + g[1] * P[k + 1] + g[2] * P[k + 2] < top - TIE) k += 3;
    const V3 v = T.rotation() * V3(P[k], P[k + 1], P[k + 2]) + T.translation();
    V3 pv, pacc;
    I.point_motion(j, v, pv, pacc);
    const double pred = which == 1 ? n.dot(pb - v) + tau * n.dot(vb - pv) : n.dot(v - pa) + tau * n.dot(pv - va);
    if (pred < best - TIE) {
      best = pred;
      side = which;
      vbest = v;
    }
  };
  scan(p.a, ja, 1.0, 1);
  if (p.self) scan(p.b, jb, -1.0, 2);
  if (side == 0) return;
  const V3 qa = side == 1 ? vbest : pa, qb = side == 2 ? vbest : pb;  // the look-ahead row's points
  I.point_motion(ja, qa, va, aa);
  I.point_motion(jb, qb, vb, ab);
  out.has_look = true;
  out.look.s = n.dot(qb - qa);
  out.look.ddot = n.dot(vb - va);
  out.look.drift = n.dot(ab - aa) + I.turn(p, qa, qb, n, out.look.s);
  for (int c = 0; c < I.model.nv; ++c) a_look[c] = 0.0;
  I.add_row(jb, qb, n, 1.0, a_look);
  I.add_row(ja, qa, n, -1.0, a_look);
  // nearly parallel rows (the two points close, or a body with one joint) are one constraint
  // twice, degenerate for the QP: the look-ahead row alone, in the witness row's place
  double dot = 0.0, nw = 0.0, nl = 0.0;
  for (int c = 0; c < I.model.nv; ++c) {
    dot += a[c] * a_look[c];
    nw += a[c] * a[c];
    nl += a_look[c] * a_look[c];
  }
  if (!(dot < PARALLEL * std::sqrt(nw) * std::sqrt(nl))) {
    for (int c = 0; c < I.model.nv; ++c) a[c] = a_look[c];
    out.witness = out.look;
    out.has_look = false;
  }
}

}  // namespace dqt
