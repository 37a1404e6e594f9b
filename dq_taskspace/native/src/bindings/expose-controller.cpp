// The compiled controller and its closed loop for Python (native/__init__.py NativeController):
// the class _core.Controller.
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings/arrays.hpp"
#include "bindings/config.hpp"
#include "control/controller.hpp"
#include "sim/closed_loop.hpp"
#include "sim/mujoco_plant.hpp"

namespace dqt {

namespace {

// the controller and the closed loop that runs it (its plant, full-rate motion, probe)
struct NativeController {
  Controller c;
  ClosedLoop loop;
  NativeController(const py::bytes& model, int frame_id, const std::string& osqp_path, const py::dict& cfg)
      : c(std::string(model), frame_id, osqp_path, read_controller_config(cfg)) {}

  void check_qv(const Arr& q, const Arr& v) const {
    const int n = c.nv();
    if (q.ndim() != 1 || q.shape(0) != n || v.ndim() != 1 || v.shape(0) != n)
      throw std::invalid_argument("q and v must have shape (" + std::to_string(n) + ",)");
  }
};

py::dict layout_dict(const NativeController& nc) {
  const auto& L = nc.c.layout();
  py::dict d;
  d["tau"] = L.tau;
  d["qdd"] = L.qdd;
  d["accel"] = L.accel;
  d["x"] = L.x;
  d["x_d"] = L.x_d;
  d["twist_d"] = L.twist_d;
  d["dtwist_d"] = L.dtwist_d;
  d["x_gov"] = L.x_gov;
  d["active"] = L.active;
  d["twist"] = L.twist;
  d["scalars"] = L.scalars;
  d["size"] = L.size;
  return d;
}

// the observer's memory (MomentumObserver.memory / restore): a loop retargeted to a new
// reference keeps its estimate, so it crosses from one controller to the next
py::dict observer_memory(const NativeController& nc) {
  const Observer& obs = nc.c.observer();
  auto arr = [](const Vec& x) { return to_numpy(x.data(), x.size()); };
  py::dict d;
  d["r"] = arr(obs.r);
  d["estimate"] = arr(obs.est);
  d["M"] = to_numpy(obs.M0);
  d["h"] = arr(obs.h0);
  d["v"] = arr(obs.v0);
  d["tau"] = arr(obs.tau);
  d["have_prev"] = obs.have_prev;
  d["have_tau"] = obs.have_tau;
  d["max_ratio_seen"] = obs.seen;
  d["bounded_steps"] = obs.bounded;
  d["updates"] = obs.updates;
  return d;
}

void set_observer_memory(NativeController& nc, const py::dict& d) {
  Observer& obs = nc.c.observer();
  const int n = nc.c.nv();
  auto get = [&](const char* key, Vec& dst) {
    auto a = py::cast<std::vector<double>>(d[key]);
    if (static_cast<int>(a.size()) != dst.size())
      throw std::invalid_argument(std::string("observer memory ") + key + ": wrong size");
    dst = Eigen::Map<Vec>(a.data(), dst.size());
  };
  get("r", obs.r);
  get("estimate", obs.est);
  get("h", obs.h0);
  get("v", obs.v0);
  get("tau", obs.tau);
  auto M = py::cast<std::vector<double>>(d["M"]);  // row-major n × n
  if (static_cast<int>(M.size()) != n * n) throw std::invalid_argument("observer memory M: wrong size");
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) obs.M0(i, j) = M[i * n + j];
  obs.have_prev = py::cast<bool>(d["have_prev"]);
  obs.have_tau = py::cast<bool>(d["have_tau"]);
  obs.seen = py::cast<double>(d["max_ratio_seen"]);
  obs.bounded = py::cast<long>(d["bounded_steps"]);
  obs.updates = py::cast<long>(d["updates"]);
}

py::tuple state_py(NativeController& nc, const Arr& q, const Arr& v) {
  nc.check_qv(q, v);
  Controller& c = nc.c;
  c.compute_state(q.data(), v.data());
  return py::make_tuple(to_numpy(c.pose(), 8), to_numpy(c.twist(), 6), to_numpy(c.J()), to_numpy(c.jdqd(), 6),
                        to_numpy(c.M()), to_numpy(c.h().data(), c.nv()));
}

// (path length [m], (K, 8) keyframes) of the last simulate
py::tuple motion_py(const NativeController& nc) {
  const auto& mt = nc.loop.motion;
  const long k = static_cast<long>(mt.keys.size() / 8);
  py::array_t<double> keys({k, 8L});
  if (k) std::memcpy(keys.mutable_data(), mt.keys.data(), mt.keys.size() * sizeof(double));
  return py::make_tuple(mt.path, keys);
}

// (t, active, |a*|, |a − a*|) per control step of the last simulate
py::tuple probe_py(const NativeController& nc) {
  const auto& p = nc.loop.probe;
  py::array_t<double> t(p.n), dem(p.n), miss(p.n);
  py::array_t<bool> act(p.n);
  for (long i = 0; i < p.n; ++i) {
    t.mutable_data()[i] = p.t[i];
    dem.mutable_data()[i] = p.demand[i];
    miss.mutable_data()[i] = p.miss[i];
    act.mutable_data()[i] = p.active[i] != 0;
  }
  return py::make_tuple(t, act, dem, miss);
}

long simulate_py(NativeController& nc, const Arr& q0, const Arr& v0, long n_steps, double dt, long control_every,
                 long log_every, bool reuse_pose, py::dict logs) {
  nc.check_qv(q0, v0);
  const long n = nc.c.nv();
  const long rows = py::cast<py::array>(logs["t"]).size();
  auto A = [&](const char* k) { return py::cast<py::array>(logs[k]); };
  py::array t = A("t"), q = A("q"), v = A("v"), tau = A("tau"), x = A("x"), xr = A("x_ref"), fb = A("fb"),
            st = A("status"), it = A("iterations"), cs = A("control_step"), us = A("control_us"),
            ls = A("lambda_switches"), sat = A("saturated"), noref = A("noref"), ost = A("osqp_status"),
            qpus = A("qp_solve_us");
  SimLogs g;
  g.t = ptr<double>(t, "t", rows, 1);
  g.q = ptr<double>(q, "q", rows, n);
  g.v = ptr<double>(v, "v", rows, n);
  g.tau = ptr<double>(tau, "tau", rows, n);
  g.x = ptr<double>(x, "x", rows, 8);
  g.x_ref = ptr<double>(xr, "x_ref", rows, 8);
  g.control_us = ptr<double>(us, "control_us", rows, 1);
  g.fb = ptr<uint8_t>(fb, "fb", rows, 1);
  g.control_step = ptr<uint8_t>(cs, "control_step", rows, 1);
  g.saturated = ptr<uint8_t>(sat, "saturated", rows, 1);
  g.noref = ptr<uint8_t>(noref, "noref", rows, 1);
  g.status = ptr<int32_t>(st, "status", rows, 1);
  g.iterations = ptr<int64_t>(it, "iterations", rows, 1);
  g.lambda_switches = ptr<int64_t>(ls, "lambda_switches", rows, 1);
  g.osqp_status = ptr<int64_t>(ost, "osqp_status", rows, 1);
  g.qp_solve_us = ptr<double>(qpus, "qp_solve_us", rows, 1);
  if (n_steps < 0 || control_every < 1 || log_every < 1)
    throw std::invalid_argument("simulate: n_steps must be >= 0, control_every and log_every >= 1");
  py::array noise;
  if (logs.contains("noise")) {  // (control steps, 2 nv): the measurement noise (closed_loop.hpp)
    noise = A("noise");
    g.noise = ptr<double>(noise, "noise", (n_steps + control_every - 1) / control_every, 2 * n);
  }
  const long need = n_steps / log_every + 1 + (n_steps % log_every ? 1 : 0);
  if (rows < need) throw std::invalid_argument("log arrays too short");
  std::vector<double> qa(q0.data(), q0.data() + n), va(v0.data(), v0.data() + n);
  py::gil_scoped_release release;  // no Python object is touched below
  return nc.loop.run(nc.c, qa.data(), va.data(), n_steps, dt, control_every, log_every, reuse_pose, g);
}

}  // namespace

void expose_controller(py::module_& m) {
  py::class_<NativeController>(m, "Controller")
      .def(py::init<const py::bytes&, int, const std::string&, const py::dict&>(), py::arg("model"),
           py::arg("frame_id"), py::arg("osqp_library"), py::arg("config"))
      .def_property_readonly("nv", [](const NativeController& nc) { return nc.c.nv(); })
      .def_property_readonly("layout", &layout_dict)
      .def_property_readonly("out",
                             [](py::object self) {
                               NativeController& nc = self.cast<NativeController&>();
                               return py::array_t<double>({nc.c.layout().size}, {sizeof(double)}, nc.c.out(), self);
                             })
      .def(
          "step",
          [](NativeController& nc, double t, const Arr& q, const Arr& v) {
            nc.check_qv(q, v);
            nc.loop.probe.reset(0);  // a Python loop over the native step: no probe of it
            return nc.c.step(t, q.data(), v.data());
          },
          py::arg("t"), py::arg("q"), py::arg("v"))
      .def(
          "bench_step",
          [](NativeController& nc, double t, const Arr& q, const Arr& v) {
            nc.check_qv(q, v);
            nc.loop.probe.reset(0);
            long ns[4];
            nc.c.bench_step(t, q.data(), v.data(), ns);
            return py::make_tuple(ns[0], ns[1], ns[2], ns[3]);
          },
          py::arg("t"), py::arg("q"), py::arg("v"))
      .def("reset", [](NativeController& nc) { nc.c.reset(); })
      .def("last_bounds",
           [](const NativeController& nc) {
             Vec lo, hi;
             nc.c.qp().last_bounds(lo, hi);
             return py::make_tuple(to_numpy(lo.data(), lo.size()), to_numpy(hi.data(), hi.size()));
           })
      .def(
          "hold_torque",
          [](NativeController& nc, std::optional<Arr> tau) {
            if (tau && tau->size() != nc.c.nv()) throw std::invalid_argument("hold_torque: expected nv torques");
            nc.c.hold_torque(tau ? tau->data() : nullptr);
          },
          py::arg("tau"))
      .def("observer_memory", &observer_memory)
      .def("set_observer_memory", &set_observer_memory, py::arg("memory"))
      .def("state", &state_py, py::arg("q"), py::arg("v"))
      .def(
          "set_plant",
          [](NativeController& nc, const py::bytes& model, const std::vector<double>& tau_limit) {
            nc.loop.set_plant(std::string(model), nc.c.frame_id(), nc.c.nv(), tau_limit);
          },
          py::arg("model"), py::arg("tau_limit"))
      .def(
          "set_dynamics",
          [](NativeController& nc, std::shared_ptr<MujocoPlant> plant) { nc.loop.set_dynamics(std::move(plant)); },
          py::arg("plant").none(true))
      .def(
          "set_record_probe", [](NativeController& nc, bool on) { nc.loop.record_probe = on; }, py::arg("on"))
      .def(
          "set_motion_steps",
          [](NativeController& nc, double step_m, double step_rad) { nc.loop.motion.set_steps(step_m, step_rad); },
          py::arg("step_m"), py::arg("step_rad"))
      .def("motion", &motion_py)
      .def("probe", &probe_py)
      .def("simulate", &simulate_py, py::arg("q0"), py::arg("v0"), py::arg("n_steps"), py::arg("dt"),
           py::arg("control_every"), py::arg("log_every"), py::arg("reuse_pose"), py::arg("logs"));
}

}  // namespace dqt
