// The module dq_taskspace.native._core: the compiled control step, its closed loop and the free
// rigid body (see control/controller.hpp, sim/closed_loop.hpp, sim/rigid_body.hpp). One
// expose-*.cpp per topic.
#include <pybind11/pybind11.h>

#include "bindings/errors.hpp"
#include "common.hpp"

namespace py = pybind11;

namespace dqt {
void expose_rigid_body(py::module_& m);
void expose_controller(py::module_& m);
void expose_plant(py::module_& m);
void expose_geometry(py::module_& m);
}  // namespace dqt

PYBIND11_MODULE(_core, m) {
  m.doc() = "dq-taskspace compiled control step and closed-loop simulation (see native/src)";
  dqt::translate_invalid_argument();
  m.attr("NMAX") = dqt::NMAX;
  m.attr("BUILD_PIN_VERSION") = DQ_BUILD_PIN_VERSION;
  m.attr("BUILD_OSQP_VERSION") = DQ_BUILD_OSQP_VERSION;
  m.attr("KERNELS") = dqt::have_avx2() ? "avx2" : "baseline";  // the copy of the kernels in use (common.hpp)
  dqt::expose_rigid_body(m);
  dqt::expose_plant(m);
  dqt::expose_controller(m);
  dqt::expose_geometry(m);
}
