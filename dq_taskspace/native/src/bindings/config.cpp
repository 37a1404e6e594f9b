// The configuration dicts into the core's structs (config.hpp).
#include "bindings/config.hpp"

#include <stdexcept>
#include <string>
#include <vector>

#include <pybind11/stl.h>

#include "trajectories/segments.hpp"

namespace dqt {

namespace {
std::vector<double> cfg_vec(const py::dict& cfg, const char* key, int size) {
  auto a = py::cast<std::vector<double>>(cfg[key]);
  if (static_cast<int>(a.size()) != size)
    throw std::invalid_argument(std::string("config ") + key + ": expected " + std::to_string(size));
  return a;
}

void cfg_copy(const py::dict& cfg, const char* key, double* dst, int size) {
  auto a = cfg_vec(cfg, key, size);
  std::copy(a.begin(), a.end(), dst);
}

std::vector<double> vec_of(const py::dict& cfg, const std::string& key) {
  return py::cast<std::vector<double>>(cfg[key.c_str()]);
}
double num(const py::dict& cfg, const char* key) { return py::cast<double>(cfg[key]); }
long ivalue(const py::dict& cfg, const std::string& key) { return py::cast<long>(cfg[key.c_str()]); }

ProfileConfig read_profile(const py::dict& cfg, const std::string& pre) {
  ProfileConfig p;
  p.q0 = vec_of(cfg, pre + "q0");
  p.dq = vec_of(cfg, pre + "dq");
  p.q1 = vec_of(cfg, pre + "q1");
  p.scaling = vec_of(cfg, pre + "scaling");
  p.still = ivalue(cfg, pre + "still") != 0;
  return p;
}

// OSQP's settings by name; an integer field takes a Python int, as TorqueQP gives them
std::vector<std::pair<std::string, double>> read_osqp_settings(const py::dict& st) {
  std::vector<std::pair<std::string, double>> out;
  for (auto item : st) {
    const std::string key = py::cast<std::string>(item.first);
    const int kind = osqp_setting_kind(key);
    if (kind == 0) throw std::invalid_argument("unknown OSQP setting " + key);
    const double value = kind == 1 ? static_cast<double>(py::cast<long>(item.second)) : py::cast<double>(item.second);
    out.emplace_back(key, value);
  }
  return out;
}

// the obstacle rows (qp/constraints/obstacles.py ObstacleAvoidance.native_config)
std::shared_ptr<ObstacleConfig> read_obstacles(const py::dict& cfg) {
  auto ob = std::make_shared<ObstacleConfig>();
  for (auto item : py::cast<py::list>(cfg["obstacle_shapes"])) {
    const py::dict d = py::cast<py::dict>(item);
    Shape sh;
    sh.kind = static_cast<int>(ivalue(d, "kind"));
    if (sh.kind < SHAPE_PLANE || sh.kind > SHAPE_BOX) throw std::invalid_argument("config obstacle kind");
    cfg_copy(d, "a", sh.a, 3);
    cfg_copy(d, "b", sh.b, 3);
    sh.radius = num(d, "radius");
    sh.margin = num(d, "margin");
    ob->shapes.push_back(sh);
  }
  ob->model = std::string(py::cast<py::bytes>(cfg["obstacle_model"]));
  ob->frames = py::cast<std::vector<int>>(cfg["obstacle_frames"]);
  ob->radius = vec_of(cfg, "obstacle_radius");
  ob->kp = num(cfg, "obstacle_kp");
  ob->kd = num(cfg, "obstacle_kd");
  ob->activation = num(cfg, "obstacle_activation");
  return ob;
}

}  // namespace

// the whole-arm rows (qp/constraints/whole_arm.py WholeArmAvoidance.native_config)
std::shared_ptr<WholeArmConfig> read_whole_arm(const py::dict& cfg) {
  auto wa = std::make_shared<WholeArmConfig>();
  wa->model = std::string(py::cast<py::bytes>(cfg["whole_arm_model"]));
  for (auto item : py::cast<py::list>(cfg["whole_arm_bodies"])) {
    const py::dict d = py::cast<py::dict>(item);
    HullConfig h;
    h.joint = static_cast<int>(ivalue(d, "joint"));
    h.points = vec_of(d, "points");
    h.triangles = py::cast<std::vector<int>>(d["triangles"]);
    cfg_copy(d, "center", h.center, 3);
    h.radius = num(d, "radius");
    wa->bodies.push_back(std::move(h));
  }
  for (auto item : py::cast<py::list>(cfg["whole_arm_obstacles"])) {
    const py::dict d = py::cast<py::dict>(item);
    GeomObstacle o;
    o.kind = static_cast<int>(ivalue(d, "kind"));
    cfg_copy(d, "a", o.a, 3);
    cfg_copy(d, "b", o.b, 3);
    o.radius = num(d, "radius");
    o.points = vec_of(d, "points");
    o.triangles = py::cast<std::vector<int>>(d["triangles"]);
    wa->obstacles.push_back(std::move(o));
  }
  for (auto item : py::cast<py::list>(cfg["whole_arm_pairs"])) {
    const auto t = py::cast<std::vector<double>>(item);
    if (t.size() != 4) throw std::invalid_argument("config whole_arm_pairs: expected [a, b, self, margin]");
    GeomPair p;
    p.a = static_cast<int>(t[0]);
    p.b = static_cast<int>(t[1]);
    p.self = t[2] != 0.0;
    p.margin = t[3];
    wa->pairs.push_back(p);
  }
  wa->kp = num(cfg, "whole_arm_kp");
  wa->kd = num(cfg, "whole_arm_kd");
  wa->activation = num(cfg, "whole_arm_activation");
  wa->self_activation = num(cfg, "whole_arm_self_activation");
  wa->lookahead = num(cfg, "whole_arm_lookahead");
  return wa;
}

namespace {
// the segmented reference (trajectories/segments.py SegmentedTrajectory.native_config)
std::shared_ptr<Segments> read_segments(const py::dict& cfg) {
  auto sg = std::make_shared<Segments>();
  cfg_copy(cfg, "seg_x0", sg->x0, 8);
  cfg_copy(cfg, "seg_xend", sg->xend, 8);
  double prev = -INF;
  for (auto item : py::cast<py::list>(cfg["seg_pieces"])) {
    const py::dict d = py::cast<py::dict>(item);
    SegmentPiece p;
    p.start = num(d, "start");
    p.end = num(d, "end");
    if (!(p.start >= prev) || !(p.end >= p.start)) throw std::invalid_argument("config seg_pieces: not in order");
    prev = p.start;
    p.straight = d.contains("straight");
    if (p.straight) {
      StraightLine& L = p.line;
      L.T = num(d, "T");
      cfg_copy(d, "q0", L.q0, 4);
      cfg_copy(d, "phi", L.phi, 3);
      cfg_copy(d, "t0", L.t0, 3);
      cfg_copy(d, "delta", L.delta, 3);
    } else {
      read_cartesian_trajectory(d, p.traj);
    }
    sg->pieces.push_back(p);
    sg->starts.push_back(p.start);
  }
  if (sg->pieces.empty()) throw std::invalid_argument("config seg_pieces: no piece");
  return sg;
}

QPConfig read_qp(const py::dict& cfg) {
  QPConfig q;
  q.tau_limit = vec_of(cfg, "tau_limit");
  q.q_home = vec_of(cfg, "q_home");
  q.v_limit = vec_of(cfg, "v_limit");
  q.accel_limit = vec_of(cfg, "accel_limit");
  q.q_lower = vec_of(cfg, "q_lower");
  q.q_upper = vec_of(cfg, "q_upper");
  q.task_weight = vec_of(cfg, "task_weight");
  q.w_posture = num(cfg, "w_posture");
  q.w_tau = num(cfg, "w_tau");
  q.posture_kp = num(cfg, "posture_kp");
  q.posture_kd = num(cfg, "posture_kd");
  q.dt = num(cfg, "dt");
  q.position_margin = num(cfg, "position_margin");
  q.max_braking = num(cfg, "max_braking");
  q.fallback_damping = num(cfg, "fallback_damping");
  q.braking_fraction = num(cfg, "braking_fraction");
  if (cfg.contains("rate_fraction")) q.rate_fraction = num(cfg, "rate_fraction");
  q.unconstrained_first = ivalue(cfg, "unconstrained_first") != 0;
  q.active_set = cfg.contains("active_set") && ivalue(cfg, "active_set") != 0;
  q.osqp_settings = read_osqp_settings(py::cast<py::dict>(cfg["osqp_settings"]));
  if (cfg.contains("obstacles") && ivalue(cfg, "obstacles") != 0) q.obstacles = read_obstacles(cfg);
  if (cfg.contains("torque_rate_max")) q.torque_rate = vec_of(cfg, "torque_rate_max");
  if (cfg.contains("whole_arm_model")) q.whole_arm = read_whole_arm(cfg);
  return q;
}
}  // namespace

void read_law(const py::dict& cfg, Law& law) {
  law.kind = static_cast<int>(py::cast<long>(cfg["law_kind"]));
  cfg_copy(cfg, "kp", law.kp, 6);
  cfg_copy(cfg, "kd", law.kd, 6);
  law.delta = py::cast<double>(cfg["delta"]);
  law.paper_sign = py::cast<long>(cfg["paper_sign"]) != 0;
  law.iso = py::cast<long>(cfg["iso"]) != 0;
}

void read_cartesian_trajectory(const py::dict& cfg, Trajectory& tr) {
  tr.kind = static_cast<int>(py::cast<long>(cfg["traj_kind"]));
  tr.ramp = py::cast<double>(cfg["ramp"]);
  if (tr.kind == TRAJ_CONST) {
    cfg_copy(cfg, "xs", tr.xs, 8);
  } else if (tr.kind == TRAJ_POSE) {
    cfg_copy(cfg, "xs", tr.xs, 8);
    cfg_copy(cfg, "xt", tr.xt, 8);
    cfg_copy(cfg, "xend", tr.xend, 8);
    cfg_copy(cfg, "xi", tr.xi, 6);
  } else if (tr.kind == TRAJ_LINE || tr.kind == TRAJ_CIRCLE || tr.kind == TRAJ_FIGURE8) {
    cfg_copy(cfg, "q0", tr.q, 4);
    cfg_copy(cfg, "t0", tr.t0, 3);
    if (tr.kind == TRAJ_LINE) {
      cfg_copy(cfg, "u", tr.u, 3);
      cfg_copy(cfg, "ub", tr.ub, 3);
    } else {
      cfg_copy(cfg, "e1", tr.e1, 3);
      cfg_copy(cfg, "e2", tr.e2, 3);
      tr.r = py::cast<double>(cfg["radius"]);
      tr.w0 = py::cast<double>(cfg["w0"]);
      tr.tilt = py::cast<double>(cfg["tilt"]);
    }
  } else {
    throw std::invalid_argument("config traj_kind: not a Cartesian trajectory");
  }
  if (cfg.contains("stop")) tr.stop = py::cast<double>(cfg["stop"]);
}

ControllerConfig read_controller_config(const py::dict& cfg) {
  ControllerConfig c;
  c.qp = read_qp(cfg);
  read_law(cfg, c.law);
  const int kind = static_cast<int>(ivalue(cfg, "traj_kind"));
  if (kind == TRAJ_JOINT) {
    c.traj.kind = kind;
    c.traj.ramp = num(cfg, "ramp");
    c.joint_path = read_profile(cfg, "joint_");
    c.joint_model = std::string(py::cast<py::bytes>(cfg["joint_model"]));
    c.joint_frame = static_cast<int>(ivalue(cfg, "joint_frame"));
    const long n_ref = ivalue(cfg, "joint_nref");  // 4 (n_ref + 1) sign references: no int overflow
    if (n_ref < 0 || n_ref > (1L << 20))
      throw std::invalid_argument("config joint_nref: must be in [0, 2^20], got " + std::to_string(n_ref));
    c.traj.n_ref = static_cast<int>(n_ref);
    c.traj.xref = vec_of(cfg, "joint_xref");
  } else if (kind == TRAJ_CONST) {
    c.traj.kind = kind;  // refused by the Controller
  } else if (kind == TRAJ_SOURCE) {  // the only source: a scenario's segmented reference
    c.traj.kind = kind;
    c.traj.source = read_segments(cfg);
  } else {
    read_cartesian_trajectory(cfg, c.traj);
  }
  c.max_position_error = num(cfg, "max_position_error");  // inf: off
  c.max_rotation_error = num(cfg, "max_rotation_error");
  c.governed_posture_scale = num(cfg, "governed_posture_scale");
  c.governor_time_constant = num(cfg, "governor_time_constant");
  c.posture = ivalue(cfg, "posture") != 0;
  if (c.posture) c.posture_path = read_profile(cfg, "posture_");
  c.observer = ivalue(cfg, "observer") != 0;
  if (c.observer) {
    c.observer_alpha = num(cfg, "observer_alpha");
    c.observer_inv_dt = num(cfg, "observer_inv_dt");
    c.observer_max_ratio = num(cfg, "observer_max_ratio");
    c.observer_bound = vec_of(cfg, "observer_bound");
    c.observer_inv_limit = vec_of(cfg, "observer_inv_limit");
  }
  c.friction = cfg.contains("friction") && ivalue(cfg, "friction") != 0;
  if (c.friction) {
    c.friction_coulomb = vec_of(cfg, "friction_coulomb");
    c.friction_viscous = vec_of(cfg, "friction_viscous");
    c.friction_inv_smoothing = num(cfg, "friction_inv_smoothing");
  }
  return c;
}

}  // namespace dqt
