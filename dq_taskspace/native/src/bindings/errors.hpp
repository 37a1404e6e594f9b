// The package's errors for the compiled modules (_core and _sweep): a std::invalid_argument
// (a refused input) raises dq_taskspace.errors.InvalidInput (a ValueError).
#pragma once

#include <exception>
#include <stdexcept>

#include <pybind11/pybind11.h>

namespace dqt {

inline void translate_invalid_argument() {
  namespace py = pybind11;
  static py::handle invalid =
      py::object(py::module_::import("dq_taskspace.errors").attr("InvalidInput")).release();
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(invalid.ptr(), e.what());
    }
  });
}

}  // namespace dqt
