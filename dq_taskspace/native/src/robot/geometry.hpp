// The arm's own collision geometry for the whole-arm rows (robot/geometry.py ArmGeometry and
// qp/constraints/whole_arm.py): one convex hull per arm body (its collision meshes and
// primitives hulled together, vertices in its parent joint's frame), the obstacles as coal
// shapes in the base frame, and the pairs (body, obstacle) and (body, body) to keep apart.
//
// Per pair at (q, v): coal::distance of the two convex shapes gives the signed distance d, the
// witness points p_a (on body a) and p_b (on b or on the obstacle) and the unit normal n from
// a to b. The witness points are taken as points fixed to their bodies; with J_p, b_p the
// point Jacobian and classical drift of such a point (LOCAL_WORLD_ALIGNED, base frame):
//   ḋ = n·(J_b − J_a) v                       (exact: the witness points' sliding is ⊥ n)
//   d̈ ≈ n·(J_b − J_a) q̈ + n·(b_b − b_a) + min(0, c_a, c_b)   (whole_arm.py, docs/obstacles.md)
// An obstacle has J_b = 0, b_b = 0.
//
// Look-ahead (lookahead τ > 0): the closest point of a hull jumps from vertex to vertex as the
// body turns, and with it ḋ. So the row's point on each hull is, among the hull's vertices v,
// the one whose separating-plane distance s_v = n·(p_b − v) (body a; n·(w − p_a) for a vertex w
// of body b in a self pair) is smallest after τ at its current rate, s_v + τ ṡ_v (n and the
// other witness held fixed); s_v ≥ d, with equality at the witness vertex. When a vertex other
// than the witness predicts less, it gets the pair's second row (its s_v, ṡ_v and drift) beside
// the witness row: both must hold (one row that flips between two tied points lets the other be
// driven in). τ = 0, or a ball or capsule obstacle: the witness row only. Two rows with a cosine
// ≥ 0.99 are one constraint twice (degenerate for the QP): the look-ahead row alone, in the
// witness row's place.
//
// Broad phase: each body's bounding sphere (centre in its joint frame, radius) and each
// obstacle's (plane: none); a pair whose bounding-sphere distance is already beyond
// `activation` past its margin skips coal.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common.hpp"

namespace dqt {

enum GeomKind { GEOM_PLANE = 0, GEOM_SPHERE = 1, GEOM_BOX = 2, GEOM_CAPSULE = 3, GEOM_CONVEX = 4 };

struct HullConfig {
  int joint = 0;                // parent joint of the reduced model (0: the base)
  std::vector<double> points;   // (k, 3) hull vertices in the joint frame [m]
  std::vector<int> triangles;   // (m, 3) hull faces (vertex indices)
  double center[3] = {};        // bounding sphere in the joint frame [m]
  double radius = 0.0;
};

struct GeomObstacle {
  int kind = GEOM_PLANE;
  double a[3] = {};             // plane: point; sphere, box: centre; capsule: end a [m]
  double b[3] = {};             // plane: unit normal; box: full size; capsule: end b [m]
  double radius = 0.0;          // sphere, capsule radius [m]
  std::vector<double> points;   // convex: hull vertices in the base frame [m]
  std::vector<int> triangles;
};

struct GeomPair {
  int a = 0;          // body index
  int b = 0;          // body index (self pair) or obstacle index
  bool self = false;
  double margin = 0;  // clearance kept [m]
};

struct WholeArmConfig {
  std::string model;  // the reduced model (model.saveToString())
  std::vector<HullConfig> bodies;
  std::vector<GeomObstacle> obstacles;
  std::vector<GeomPair> pairs;
  double kp = 100.0, kd = 20.0, activation = 0.3, self_activation = 0.1;
  double lookahead = 0.1;  // τ [s]
};

// one row of a pair: row·q̈ ≥ −drift − k_d ddot − k_p (s − margin)
struct PointRow {
  double s = 0;        // the row's distance [m]
  double ddot = 0;     // its rate [m/s]
  double drift = 0;    // n·(b_b − b_a) at the row's points plus the turn term [m/s²]
};

// one pair's distance and its two rows' data
struct PairRow {
  double d = 0;        // signed distance (coal) [m]
  PointRow witness;    // on coal's witness points (s = d), or the look-ahead row (parallel)
  PointRow look;       // on the look-ahead vertex (when has_look)
  bool has_look = false;
  double pa[3] = {}, pb[3] = {}, n[3] = {};  // coal's witness points and normal
};

class ArmGeometry {
 public:
  explicit ArmGeometry(const WholeArmConfig& cfg);
  ~ArmGeometry();
  ArmGeometry(const ArmGeometry&) = delete;
  ArmGeometry& operator=(const ArmGeometry&) = delete;

  int nv() const;
  int nq() const;
  int pairs() const;
  // the kinematics of every joint at (q, v) (forward kinematics with q̈ = 0, joint Jacobians)
  void update(const double* q, const double* v);
  // after update: a lower bound of pair k's distance [m] from the bounding spheres (−∞: none)
  double lower_bound(int k) const;
  // after update: pair k's distance, witness points, and its rows n·(J_b − J_a) (nv each):
  // `a` on the witness points (or the look-ahead vertex when the two are nearly parallel),
  // `a_look` on the look-ahead vertex (when out.has_look)
  void row(int k, double* a, double* a_look, PairRow& out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dqt
