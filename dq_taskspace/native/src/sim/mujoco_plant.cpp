// The MuJoCo plant (mujoco_plant.hpp). MuJoCo's own types come from the wheel's headers; its
// functions are looked up with dlsym in the library the caller names (the mujoco wheel's
// libmujoco.so), so the module neither links MuJoCo nor needs it unless a MuJoCo plant is made.
#include "sim/mujoco_plant.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <string>

#include <mujoco/mujoco.h>

namespace dqt {

struct MujocoPlant::Api {
  decltype(&mj_version) version = nullptr;
  decltype(&mj_parseXMLString) parse = nullptr;
  decltype(&mj_compile) compile = nullptr;
  decltype(&mjs_getError) spec_error = nullptr;
  decltype(&mj_deleteSpec) delete_spec = nullptr;
  decltype(&mj_makeData) make_data = nullptr;
  decltype(&mj_deleteData) delete_data = nullptr;
  decltype(&mj_deleteModel) delete_model = nullptr;
  decltype(&mj_resetData) reset_data = nullptr;
  decltype(&mj_forward) forward = nullptr;
  decltype(&mj_step) step = nullptr;
  decltype(&mj_contactForce) contact_force = nullptr;
  decltype(&mj_fullM) full_m = nullptr;
  decltype(&mj_id2name) id2name = nullptr;
  void (**user_error)(const char*) = nullptr;
};

namespace {

// MuJoCo calls its error hook and expects it not to return: the hook throws, and the plant's
// calls catch it (the Python bindings of MuJoCo install the same kind of hook).
[[noreturn]] void throw_mujoco_error(const char* msg) { throw std::runtime_error(std::string("MuJoCo: ") + msg); }

template <class F>
void bind(void* lib, const char* name, F& fn) {
  fn = reinterpret_cast<F>(dlsym(lib, name));
  if (!fn) throw std::runtime_error(std::string("MuJoCo library has no ") + name);
}

const MujocoPlant::Api* load_api(const std::string& library) {
  static std::mutex lock;
  static std::string loaded;
  static MujocoPlant::Api api;
  std::lock_guard<std::mutex> guard(lock);
  if (!loaded.empty()) {
    if (loaded != library) throw std::runtime_error("MuJoCo is already loaded from " + loaded);
    return &api;
  }
  void* lib = dlopen(library.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!lib) throw std::runtime_error(std::string("cannot load MuJoCo: ") + dlerror());
  MujocoPlant::Api a;
  bind(lib, "mj_version", a.version);
  bind(lib, "mj_parseXMLString", a.parse);
  bind(lib, "mj_compile", a.compile);
  bind(lib, "mjs_getError", a.spec_error);
  bind(lib, "mj_deleteSpec", a.delete_spec);
  bind(lib, "mj_makeData", a.make_data);
  bind(lib, "mj_deleteData", a.delete_data);
  bind(lib, "mj_deleteModel", a.delete_model);
  bind(lib, "mj_resetData", a.reset_data);
  bind(lib, "mj_forward", a.forward);
  bind(lib, "mj_step", a.step);
  bind(lib, "mj_contactForce", a.contact_force);
  bind(lib, "mj_fullM", a.full_m);
  bind(lib, "mj_id2name", a.id2name);
  bind(lib, "mju_user_error", a.user_error);
  if (a.version() != mjVERSION_HEADER) {
    throw std::runtime_error("MuJoCo library version " + std::to_string(a.version()) + " differs from the headers' " +
                             std::to_string(mjVERSION_HEADER) + " the module was built with");
  }
  if (*a.user_error == nullptr) *a.user_error = throw_mujoco_error;
  api = a;
  loaded = library;
  return &api;
}

}  // namespace

MujocoPlant::MujocoPlant(const std::string& library, const std::string& mjcf) : api_(load_api(library)) {
  char err[1024] = {0};
  mjSpec* spec = api_->parse(mjcf.c_str(), nullptr, err, sizeof(err));
  if (!spec) throw std::invalid_argument(std::string("MuJoCo model: ") + err);
  mjModel* m = api_->compile(spec, nullptr);
  if (!m) {
    std::string msg = api_->spec_error(spec);
    api_->delete_spec(spec);
    throw std::invalid_argument("MuJoCo model: " + msg);
  }
  api_->delete_spec(spec);
  m_ = m;
  d_ = api_->make_data(m);
  if (!d_) {
    api_->delete_model(m);
    throw std::runtime_error("MuJoCo: cannot allocate the model's data");
  }
  if (m->nu != m->nv) {
    api_->delete_data(d_);
    api_->delete_model(m);
    throw std::invalid_argument("MuJoCo model: one torque motor per joint is expected");
  }
  contacts_.bodies.assign(m->nbody, 0);
}

MujocoPlant::~MujocoPlant() {
  if (d_) api_->delete_data(d_);
  if (m_) api_->delete_model(m_);
}

int MujocoPlant::nq() const { return m_->nq; }
int MujocoPlant::nv() const { return m_->nv; }
double MujocoPlant::timestep() const { return m_->opt.timestep; }
int MujocoPlant::nbody() const { return m_->nbody; }
const double* MujocoPlant::q() const { return d_->qpos; }
const double* MujocoPlant::v() const { return d_->qvel; }

std::string MujocoPlant::body_name(int body) const {
  if (body < 0 || body >= m_->nbody) return "";
  const char* name = api_->id2name(m_, mjOBJ_BODY, body);
  return name ? name : "";
}

void MujocoPlant::reset(const double* q, const double* v) {
  api_->reset_data(m_, d_);
  std::copy(q, q + m_->nq, d_->qpos);
  std::copy(v, v + m_->nv, d_->qvel);
  api_->forward(m_, d_);
}

void MujocoPlant::record_contacts() {
  bool any = false;
  for (int i = 0; i < d_->ncon; ++i) {
    const mjContact& c = d_->contact[i];
    const int g0 = c.geom[0], g1 = c.geom[1];
    if (g0 < 0 || g1 < 0) continue;
    const bool o0 = m_->geom_contype[g0] == 0, o1 = m_->geom_contype[g1] == 0;
    if (o0 == o1) continue;  // arm-arm pairs do not collide; obstacle-obstacle neither
    any = true;
    const int arm = o0 ? g1 : g0;
    contacts_.bodies[m_->geom_bodyid[arm]] = 1;
    mjtNum f[6];
    api_->contact_force(m_, d_, i, f);
    contacts_.max_force_n = std::max(contacts_.max_force_n, std::abs(f[0]));
  }
  if (any) ++contacts_.steps;
}

bool MujocoPlant::apply(const double* tau, double period) {
  const double h = m_->opt.timestep;
  const long n = std::lround(period / h);
  if (n < 1 || std::abs(n * h - period) > 1e-9 * period) {
    throw std::invalid_argument("the control period is not a whole number of MuJoCo timesteps");
  }
  std::copy(tau, tau + m_->nu, d_->ctrl);
  for (long k = 0; k < n; ++k) {
    api_->step(m_, d_);
    record_contacts();
  }
  for (int i = 0; i < m_->nv; ++i) {
    if (!std::isfinite(d_->qvel[i]) || !std::isfinite(d_->qpos[i])) return false;
  }
  return true;
}

void MujocoPlant::dynamics(double* M, double* h) {
  api_->forward(m_, d_);
  api_->full_m(m_, d_, M);
  std::copy(d_->qfrc_bias, d_->qfrc_bias + m_->nv, h);
}

}  // namespace dqt
