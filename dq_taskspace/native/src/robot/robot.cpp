// Pinocchio calls of the compiled step: see robot.hpp. With collision.cpp the only files of the
// core that include Pinocchio (compile time: every other file sees only their headers).
#include "robot/robot.hpp"

#include "geometry/dualquat.hpp"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/compute-all-terms.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace dqt {

using Vec = Eigen::VectorXd;

struct RobotTerms::Impl {
  pinocchio::Model model;
  pinocchio::Data data, gdata, kdata;  // the State and ABA; gravity and pose; motion
  pinocchio::FrameIndex fid = 0;
  Eigen::Matrix<double, 6, Eigen::Dynamic> Jp;
  Eigen::VectorXd zero;  // q̈ = 0
  double sink[12] = {};  // pinocchio_calls' frame velocity and acceleration, stored as state()
                         // stores them (a result left unused would not be computed in full)

  // the kinematics and dynamics of state() in two passes: crba (WORLD convention) gives M (upper
  // triangle), oMi and the joint Jacobians; nonLinearEffects gives nle, the joint velocities v
  // and a_gf, the joint accelerations of q̈ = 0 with the base accelerating at −g; the EE joint's
  // a of q̈ = 0 (what forwardKinematics(q, v, 0) writes, read by getFrameAcceleration) is then
  // a_gf + ⁱX₀ g. The same M, h, J, J̇q̇ as forwardKinematics(q, v, 0) + crba +
  // nonLinearEffects (tests/unit/test_native.py, 1e-12), one kinematic pass fewer.
  void terms(const Eigen::Map<const Vec>& q, const Eigen::Map<const Vec>& v) {
    pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);
    pinocchio::nonLinearEffects(model, data, q, v);
    const auto jid = model.frames[fid].parentJoint;
    data.a[jid] = data.a_gf[jid] + data.oMi[jid].actInv(model.gravity);
  }
  // the three passes the step made before (and the minimal floor): forwardKinematics
  // (q, v, 0) + crba + nonLinearEffects
  void terms_fk(const Eigen::Map<const Vec>& q, const Eigen::Map<const Vec>& v) {
    pinocchio::forwardKinematics(model, data, q, v, zero);
    pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);
    pinocchio::nonLinearEffects(model, data, q, v);
  }
};

namespace {
// SE3ToXYZQUAT then dq_from_xyzquat_list (robot/model.py): q_w >= 0
void dq_of(const pinocchio::SE3& T, double* x) {
  const Eigen::Quaterniond quat(T.rotation());
  const double sg = quat.w() < 0.0 ? -1.0 : 1.0;
  const double q[4] = {sg * quat.w(), sg * quat.x(), sg * quat.y(), sg * quat.z()};
  const double t[3] = {T.translation()[0], T.translation()[1], T.translation()[2]};
  pose8(q, t, x);
}

// The model text arrives sealed (native/__init__.py seal_model): "dqts-model <crc32 hex>
// <length>\n" + Model::saveToString(). Pinocchio's own text reader crashes on some corrupted
// texts (a token dropped), so a text whose CRC-32 (zlib's) or length differs is refused before
// Pinocchio reads it. Returns the body.
std::uint32_t crc32(const char* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= static_cast<unsigned char>(p[i]);
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

std::string unseal(const std::string& sealed) {
  static const std::string tag = "dqts-model ";
  const auto nl = sealed.find('\n');
  if (sealed.compare(0, tag.size(), tag) != 0 || nl == std::string::npos || nl > 64)
    throw std::invalid_argument("model: not a sealed model text (dq_taskspace.native.seal_model)");
  unsigned long crc = 0;
  unsigned long long len = 0;
  const std::string head = sealed.substr(tag.size(), nl - tag.size());
  if (std::sscanf(head.c_str(), "%8lx %llu", &crc, &len) != 2)
    throw std::invalid_argument("model: not a sealed model text (dq_taskspace.native.seal_model)");
  const std::size_t n = sealed.size() - nl - 1;
  if (n != len || crc32(sealed.data() + nl + 1, n) != static_cast<std::uint32_t>(crc))
    throw std::invalid_argument("model: the model text is corrupted (its length or CRC-32 differs)");
  return sealed.substr(nl + 1);
}

// A model read from text is checked before any Data is made of it (pinocchio::Data's
// constructor trusts the model's tables: a corrupted text crashed there): the tables agree in
// length, every joint's parent comes before it and its q/v slices lie inside nq/nv, every
// frame's parents exist, the limit vectors have nq/nv entries. Throws std::invalid_argument.
void check_model(const pinocchio::Model& m) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("model: " + what); };
  const int nj = m.njoints;
  if (nj < 1 || nj > 4096 || m.nq < 0 || m.nv < 0 || m.nq > 4 * 4096 || m.nv > 4 * 4096)
    bad("implausible sizes (njoints " + std::to_string(nj) + ", nq " + std::to_string(m.nq) +
        ", nv " + std::to_string(m.nv) + ")");
  const auto n = static_cast<std::size_t>(nj);
  if (m.joints.size() != n || m.parents.size() != n || m.inertias.size() != n ||
      m.jointPlacements.size() != n || m.names.size() != n || m.idx_qs.size() != n ||
      m.nqs.size() != n || m.idx_vs.size() != n || m.nvs.size() != n ||
      m.children.size() != n || m.subtrees.size() != n || m.supports.size() != n)
    bad("its joint tables differ in length");
  if (m.nbodies != nj) bad("nbodies differs from njoints");
  for (int i = 1; i < nj; ++i) {
    const auto& j = m.joints[static_cast<std::size_t>(i)];
    const int iq = j.idx_q(), iv = j.idx_v(), jq = j.nq(), jv = j.nv();
    if (static_cast<int>(m.parents[i]) >= i) bad("joint " + std::to_string(i) + " comes before its parent");
    if (iq < 0 || jq < 0 || iq + jq > m.nq || iv < 0 || jv < 0 || iv + jv > m.nv ||
        m.idx_qs[i] != iq || m.nqs[i] != jq || m.idx_vs[i] != iv || m.nvs[i] != jv ||
        static_cast<int>(j.id()) != i)
      bad("joint " + std::to_string(i) + "'s configuration slices are inconsistent");
    for (const auto c : m.children[i])
      if (c >= n) bad("joint " + std::to_string(i) + " has a child out of range");
    for (const auto s : m.supports[i])
      if (s >= n) bad("joint " + std::to_string(i) + " has a support out of range");
    for (const auto s : m.subtrees[i])
      if (s >= n) bad("joint " + std::to_string(i) + " has a subtree entry out of range");
  }
  if (m.nframes < 0 || m.frames.size() != static_cast<std::size_t>(m.nframes)) bad("nframes differs from its frames");
  for (const auto& f : m.frames)
    if (f.parentJoint >= n || f.parentFrame >= m.frames.size()) bad("frame " + f.name + " has a parent out of range");
  const auto nq = static_cast<Eigen::Index>(m.nq), nv = static_cast<Eigen::Index>(m.nv);
  if (m.lowerPositionLimit.size() != nq || m.upperPositionLimit.size() != nq ||
      m.velocityLimit.size() != nv || m.effortLimit.size() != nv || m.armature.size() != nv ||
      m.rotorInertia.size() != nv || m.rotorGearRatio.size() != nv || m.friction.size() != nv ||
      m.damping.size() != nv)
    bad("its limit vectors do not have nq/nv entries");
}

// the LOCAL frame velocity [ω; v] and spatial acceleration [ω̇; a] of the last kinematics pass
void frame_motion(const pinocchio::Model& m, const pinocchio::Data& d, pinocchio::FrameIndex fid, double* twist,
                  double* dtwist) {
  const pinocchio::Motion vel = pinocchio::getFrameVelocity(m, d, fid, pinocchio::LOCAL);
  const pinocchio::Motion acc = pinocchio::getFrameAcceleration(m, d, fid, pinocchio::LOCAL);
  for (int i = 0; i < 3; ++i) {
    twist[i] = vel.angular()[i];
    twist[3 + i] = vel.linear()[i];
    dtwist[i] = acc.angular()[i];
    dtwist[3 + i] = acc.linear()[i];
  }
}
}  // namespace

RobotTerms::RobotTerms(const std::string& model_text, int frame_id) : impl_(new Impl) {
  try {
    impl_->model.loadFromString(unseal(model_text));
  } catch (const std::invalid_argument&) {
    throw;
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("model: not a Pinocchio model text (") + e.what() + ")");
  }
  check_model(impl_->model);
  if (frame_id < 0 || frame_id >= static_cast<int>(impl_->model.nframes))
    throw std::invalid_argument("frame id " + std::to_string(frame_id) + " out of range");
  impl_->fid = static_cast<pinocchio::FrameIndex>(frame_id);
  impl_->data = pinocchio::Data(impl_->model);
  impl_->gdata = pinocchio::Data(impl_->model);
  impl_->kdata = pinocchio::Data(impl_->model);
  impl_->Jp = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, impl_->model.nv);
  impl_->zero = Eigen::VectorXd::Zero(impl_->model.nv);
}

RobotTerms::~RobotTerms() = default;

int RobotTerms::nq() const { return impl_->model.nq; }
int RobotTerms::nv() const { return impl_->model.nv; }

void RobotTerms::state(const double* q, const double* v, double* x, double* twist, double* jdqd,
                       Eigen::MatrixXd& J, Eigen::MatrixXd& M, Eigen::VectorXd& h) {
  auto& m = impl_->model;
  auto& d = impl_->data;
  const auto fid = impl_->fid;
  Eigen::Map<const Vec> qm(q, m.nq), vm(v, m.nv);
  impl_->terms(qm, vm);
  dq_of(pinocchio::updateFramePlacement(m, d, fid), x);
  auto& Jp = impl_->Jp;
  pinocchio::getFrameJacobian(m, d, fid, pinocchio::LOCAL, Jp);
  const int n = m.nv;
  if (J.rows() != 6 || J.cols() != n) J.resize(6, n);
  if (M.rows() != n || M.cols() != n) M.resize(n, n);
  if (h.size() != n) h.resize(n);
  const double* jp = Jp.data();  // [linear; angular] → [angular; linear], column by column
  double* jo = J.data();
  for (int j = 0; j < 6 * n; j += 6) {
    std::memcpy(jo + j, jp + j + 3, 3 * sizeof(double));
    std::memcpy(jo + j + 3, jp + j, 3 * sizeof(double));
  }
  frame_motion(m, d, fid, twist, jdqd);
  double* mo = M.data();  // Pinocchio fills the upper triangle: copied whole, then mirrored
  std::memcpy(mo, d.M.data(), static_cast<std::size_t>(n) * n * sizeof(double));
  for (int j = 0; j < n; ++j)
    for (int i = j + 1; i < n; ++i) mo[i + n * j] = mo[j + n * i];
  std::memcpy(h.data(), d.nle.data(), static_cast<std::size_t>(n) * sizeof(double));
}

void RobotTerms::pinocchio_calls(const double* q, const double* v, int which) {
  auto& m = impl_->model;
  auto& d = impl_->data;
  const auto fid = impl_->fid;
  Eigen::Map<const Vec> qm(q, m.nq), vm(v, m.nv);
  if (which == COMPUTE_ALL_TERMS) pinocchio::computeAllTerms(m, d, qm, vm);
  else if (which == FK_CRBA_NLE) impl_->terms_fk(qm, vm);
  else impl_->terms(qm, vm);
  pinocchio::updateFramePlacement(m, d, fid);
  pinocchio::getFrameJacobian(m, d, fid, pinocchio::LOCAL, impl_->Jp);
  frame_motion(m, d, fid, impl_->sink, impl_->sink + 6);
}

void RobotTerms::gravity(const double* q, Eigen::VectorXd& g) {
  Eigen::Map<const Vec> qm(q, impl_->model.nq);
  g = pinocchio::computeGeneralizedGravity(impl_->model, impl_->gdata, qm);
}

void RobotTerms::pose(const double* q, double* x) {
  auto& m = impl_->model;
  auto& d = impl_->gdata;
  Eigen::Map<const Vec> qm(q, m.nq);
  pinocchio::forwardKinematics(m, d, qm);
  dq_of(pinocchio::updateFramePlacement(m, d, impl_->fid), x);
}

void RobotTerms::motion(const double* q, const double* v, const double* a, double* x, double* twist,
                        double* dtwist) {
  auto& m = impl_->model;
  auto& d = impl_->kdata;
  const auto fid = impl_->fid;
  Eigen::Map<const Vec> qm(q, m.nq), vm(v, m.nv), am(a, m.nv);
  pinocchio::forwardKinematics(m, d, qm, vm, am);
  dq_of(pinocchio::updateFramePlacement(m, d, fid), x);
  frame_motion(m, d, fid, twist, dtwist);
}

void RobotTerms::aba(const double* q, const double* v, const double* tau, double* a) {
  auto& m = impl_->model;
  auto& d = impl_->data;
  Eigen::Map<const Vec> qm(q, m.nq), vm(v, m.nv), tm(tau, m.nv);
  pinocchio::aba(m, d, qm, vm, tm);
  Eigen::Map<Vec>(a, m.nv) = d.ddq;
}

void RobotTerms::integrate(const double* q, const double* dv, double* q_out) {
  auto& m = impl_->model;
  Eigen::Map<const Vec> qm(q, m.nq), dm(dv, m.nv);
  Eigen::Map<Vec> out(q_out, m.nq);
  pinocchio::integrate(m, qm, dm, out);
}

}  // namespace dqt
