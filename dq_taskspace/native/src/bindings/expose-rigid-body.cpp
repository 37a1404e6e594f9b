// The free rigid body's loop for Python (sim/rigid_body.py simulate, backend "native").
#include <vector>

#include <pybind11/pybind11.h>

#include "bindings/arrays.hpp"
#include "bindings/config.hpp"
#include "sim/rigid_body.hpp"

namespace dqt {

void expose_rigid_body(py::module_& m) {
  m.def(
      "rigid_simulate",
      [](const py::dict& cfg, const Arr& x0, const Arr& w0, long n_steps, double dt, py::dict logs) {
        if (x0.ndim() != 1 || x0.shape(0) != 8 || w0.ndim() != 1 || w0.shape(0) != 6)
          throw std::invalid_argument("x0 must have shape (8,) and twist0 (6,)");
        if (n_steps < 0) throw std::invalid_argument("n_steps must be >= 0");
        Law law;
        read_law(cfg, law);
        Trajectory traj;
        read_cartesian_trajectory(cfg, traj);
        const long rows = n_steps + 1;
        auto A = [&](const char* k) { return py::cast<py::array>(logs[k]); };
        py::array t = A("t"), x = A("x"), w = A("twist"), a = A("accel"), xr = A("x_ref");
        double *pt = ptr<double>(t, "t", rows, 1), *px = ptr<double>(x, "x", rows, 8),
               *pw = ptr<double>(w, "twist", rows, 6), *pa = ptr<double>(a, "accel", rows, 6),
               *pxr = ptr<double>(xr, "x_ref", rows, 8);
        std::vector<double> xa(x0.data(), x0.data() + 8), wa(w0.data(), w0.data() + 6);
        long r;
        {
          py::gil_scoped_release release;  // no Python object is touched below
          r = rigid_simulate(law, traj, xa.data(), wa.data(), n_steps, dt, pt, px, pw, pa, pxr);
        }
        return py::make_tuple(r, law.switches);
      },
      py::arg("config"), py::arg("x0"), py::arg("twist0"), py::arg("n_steps"), py::arg("dt"), py::arg("logs"),
      "The free rigid body under a law (sim/rigid_body.py simulate, cg2): (rows or -(k+1), λ switches).");
}

}  // namespace dqt
