// OSQP's C API, resolved from the osqp wheel's own library (ext_builtin), loaded with dlopen from
// the path Python gives: osqp_setup, osqp_update_data_vec, osqp_update_data_mat, osqp_warm_start,
// osqp_update_rho, osqp_solve are called through function pointers, the very build the Python path calls, so both
// see the same iterates. The version string and the settings layout are checked before the first
// use. Only the wheel's public headers are compiled against (osqp_configure.h).
#pragma once

#include <string>

extern "C" {
#include "osqp.h"
}

namespace dqt {

struct OsqpApi {
  void* handle = nullptr;
  decltype(&::osqp_version) version = nullptr;
  decltype(&::osqp_set_default_settings) set_default_settings = nullptr;
  decltype(&::osqp_setup) setup = nullptr;
  decltype(&::osqp_update_data_vec) update_data_vec = nullptr;
  decltype(&::osqp_update_data_mat) update_data_mat = nullptr;
  decltype(&::osqp_warm_start) warm_start = nullptr;
  decltype(&::osqp_update_rho) update_rho = nullptr;
  decltype(&::osqp_solve) solve = nullptr;
  decltype(&::osqp_cleanup) cleanup = nullptr;

  explicit OsqpApi(const std::string& path);
  ~OsqpApi();
  OsqpApi(const OsqpApi&) = delete;
  OsqpApi& operator=(const OsqpApi&) = delete;
};

// the settings given by name (TorqueQP's OSQP settings, qp/torque_qp.py): 0 unknown, 1 an integer
// field, 2 a floating-point one
int osqp_setting_kind(const std::string& key);
// s.<key> = value (an integer field takes the integral value); std::invalid_argument when unknown
void set_osqp_setting(OSQPSettings& s, const std::string& key, double value);

}  // namespace dqt
