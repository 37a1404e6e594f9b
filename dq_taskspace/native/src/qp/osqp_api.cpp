// OSQP's C API from the osqp wheel's library (osqp_api.hpp).
#include "qp/osqp_api.hpp"

#include <dlfcn.h>

#include <cstring>
#include <stdexcept>

namespace dqt {

OsqpApi::OsqpApi(const std::string& path) {
  handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) throw std::runtime_error("cannot load the OSQP library " + path + ": " + dlerror());
  auto get = [&](const char* name) {
    void* f = dlsym(handle, name);
    if (!f) throw std::runtime_error(std::string("OSQP library has no symbol ") + name);
    return f;
  };
  version = reinterpret_cast<decltype(version)>(get("osqp_version"));
  set_default_settings = reinterpret_cast<decltype(set_default_settings)>(get("osqp_set_default_settings"));
  setup = reinterpret_cast<decltype(setup)>(get("osqp_setup"));
  update_data_vec = reinterpret_cast<decltype(update_data_vec)>(get("osqp_update_data_vec"));
  update_data_mat = reinterpret_cast<decltype(update_data_mat)>(get("osqp_update_data_mat"));
  warm_start = reinterpret_cast<decltype(warm_start)>(get("osqp_warm_start"));
  update_rho = reinterpret_cast<decltype(update_rho)>(get("osqp_update_rho"));
  solve = reinterpret_cast<decltype(solve)>(get("osqp_solve"));
  cleanup = reinterpret_cast<decltype(cleanup)>(get("osqp_cleanup"));
  // the settings struct of the headers compiled against must be the library's: its
  // defaults (osqp_api_constants.h) land in the fields they name
  OSQPSettings s;
  std::memset(&s, 0, sizeof(s));
  set_default_settings(&s);
  if (s.max_iter != OSQP_MAX_ITER || s.eps_abs != OSQP_EPS_ABS || s.check_termination != OSQP_CHECK_TERMINATION ||
      s.polish_refine_iter != OSQP_POLISH_REFINE_ITER || s.delta != OSQP_DELTA || s.time_limit != OSQP_TIME_LIMIT) {
    throw std::runtime_error("the OSQP library's settings layout differs from the headers compiled against");
  }
}

OsqpApi::~OsqpApi() {
  if (handle) dlclose(handle);
}

namespace {
const char* const INT_SETTINGS[] = {"device", "linsys_solver", "verbose", "warm_starting", "scaling", "polishing",
                                    "rho_is_vec", "cg_max_iter", "cg_tol_reduction", "cg_precond", "adaptive_rho",
                                    "adaptive_rho_interval", "max_iter", "scaled_termination", "check_termination",
                                    "check_dualgap", "polish_refine_iter"};
const char* const FLOAT_SETTINGS[] = {"rho", "sigma", "alpha", "cg_tol_fraction", "adaptive_rho_fraction",
                                      "adaptive_rho_tolerance", "eps_abs", "eps_rel", "eps_prim_inf", "eps_dual_inf",
                                      "time_limit", "delta"};
}  // namespace

int osqp_setting_kind(const std::string& key) {
  for (const char* k : INT_SETTINGS)
    if (key == k) return 1;
  for (const char* k : FLOAT_SETTINGS)
    if (key == k) return 2;
  return 0;
}

void set_osqp_setting(OSQPSettings& s, const std::string& key, double value) {
  auto i = [&]() { return static_cast<OSQPInt>(value); };
  auto f = [&]() { return value; };
  if (key == "device") s.device = i();
  else if (key == "linsys_solver") s.linsys_solver = static_cast<osqp_linsys_solver_type>(i());
  else if (key == "verbose") s.verbose = i();
  else if (key == "warm_starting") s.warm_starting = i();
  else if (key == "scaling") s.scaling = i();
  else if (key == "polishing") s.polishing = i();
  else if (key == "rho") s.rho = f();
  else if (key == "rho_is_vec") s.rho_is_vec = i();
  else if (key == "sigma") s.sigma = f();
  else if (key == "alpha") s.alpha = f();
  else if (key == "cg_max_iter") s.cg_max_iter = i();
  else if (key == "cg_tol_reduction") s.cg_tol_reduction = i();
  else if (key == "cg_tol_fraction") s.cg_tol_fraction = f();
  else if (key == "cg_precond") s.cg_precond = static_cast<osqp_precond_type>(i());
  else if (key == "adaptive_rho") s.adaptive_rho = i();
  else if (key == "adaptive_rho_interval") s.adaptive_rho_interval = i();
  else if (key == "adaptive_rho_fraction") s.adaptive_rho_fraction = f();
  else if (key == "adaptive_rho_tolerance") s.adaptive_rho_tolerance = f();
  else if (key == "max_iter") s.max_iter = i();
  else if (key == "eps_abs") s.eps_abs = f();
  else if (key == "eps_rel") s.eps_rel = f();
  else if (key == "eps_prim_inf") s.eps_prim_inf = f();
  else if (key == "eps_dual_inf") s.eps_dual_inf = f();
  else if (key == "scaled_termination") s.scaled_termination = i();
  else if (key == "check_termination") s.check_termination = i();
  else if (key == "check_dualgap") s.check_dualgap = i();
  else if (key == "time_limit") s.time_limit = f();
  else if (key == "delta") s.delta = f();
  else if (key == "polish_refine_iter") s.polish_refine_iter = i();
  else throw std::invalid_argument("unknown OSQP setting " + key);
}

}  // namespace dqt
