// numpy <-> C++ helpers of the bindings (pybind11 only here and in bindings/*.cpp).
#pragma once

#include <cstring>
#include <stdexcept>
#include <string>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "common.hpp"

namespace dqt {
namespace py = pybind11;

using Arr = py::array_t<double, py::array::c_style | py::array::forcecast>;

// the data of a caller's log array of rows × cols elements of T (C-contiguous, writeable)
template <typename T>
T* ptr(py::array& a, const char* name, long rows, long cols) {
  if (!a.dtype().is(py::dtype::of<T>()) || !(a.flags() & py::array::c_style) || !a.writeable())
    throw std::invalid_argument(std::string("log array ") + name + ": wrong dtype or not C-contiguous/writeable");
  if (a.size() != rows * cols) throw std::invalid_argument(std::string("log array ") + name + ": wrong size");
  return static_cast<T*>(a.mutable_data());
}

// new numpy arrays (copies) of a vector and of a matrix (row-major, numpy's order)
inline py::array_t<double> to_numpy(const double* x, Eigen::Index size) {
  py::array_t<double> a(size);
  std::memcpy(a.mutable_data(), x, size * sizeof(double));
  return a;
}

inline py::array_t<double> to_numpy(const Mat& m) {
  py::array_t<double> a({m.rows(), m.cols()});
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(a.mutable_data(), m.rows(),
                                                                                       m.cols()) = m;
  return a;
}

}  // namespace dqt
