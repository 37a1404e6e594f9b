// The MuJoCo plant for Python (sim/plant.py MujocoPlant): the class _core.MujocoPlant, shared
// with the closed loop that drives it (Controller.set_mujoco_plant).
#include <memory>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings/arrays.hpp"
#include "sim/mujoco_plant.hpp"

namespace dqt {

namespace {

void check_size(const Arr& a, int n, const char* name) {
  if (a.ndim() != 1 || a.shape(0) != n)
    throw std::invalid_argument(std::string(name) + " must have shape (" + std::to_string(n) + ",)");
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(a.data()[i])) throw std::invalid_argument(std::string(name) + " must be finite");
}

py::tuple contacts_py(const MujocoPlant& p) {
  const ContactStats& s = p.contacts();
  std::vector<std::string> bodies;
  for (int b = 0; b < static_cast<int>(s.bodies.size()); ++b)
    if (s.bodies[b]) bodies.push_back(p.body_name(b));
  return py::make_tuple(s.steps, s.max_force_n, bodies);
}

py::tuple dynamics_py(MujocoPlant& p) {
  const int n = p.nv();
  Mat M(n, n);
  std::vector<double> Mrow(static_cast<size_t>(n) * n), h(n);
  p.dynamics(Mrow.data(), h.data());
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) M(i, j) = Mrow[static_cast<size_t>(i) * n + j];
  return py::make_tuple(to_numpy(M), to_numpy(h.data(), n));
}

}  // namespace

void expose_plant(py::module_& m) {
  py::class_<MujocoPlant, std::shared_ptr<MujocoPlant>>(m, "MujocoPlant")
      .def(py::init<const std::string&, const std::string&>(), py::arg("library"), py::arg("mjcf"))
      .def_property_readonly("nv", &MujocoPlant::nv)
      .def_property_readonly("timestep", &MujocoPlant::timestep)
      .def(
          "reset",
          [](MujocoPlant& p, const Arr& q, const Arr& v) {
            check_size(q, p.nq(), "q");
            check_size(v, p.nv(), "v");
            p.reset(q.data(), v.data());
          },
          py::arg("q"), py::arg("v"))
      .def("q", [](const MujocoPlant& p) { return to_numpy(p.q(), p.nq()); })
      .def("v", [](const MujocoPlant& p) { return to_numpy(p.v(), p.nv()); })
      .def(
          "apply",
          [](MujocoPlant& p, const Arr& tau, double period) {
            check_size(tau, p.nv(), "tau");
            if (!(period > 0.0) || !std::isfinite(period)) throw std::invalid_argument("period must be > 0");
            return p.apply(tau.data(), period);
          },
          py::arg("tau"), py::arg("period"))
      .def("dynamics", &dynamics_py)
      .def("contacts", &contacts_py)
      .def("clear_contacts", &MujocoPlant::clear_contacts);
}

}  // namespace dqt
