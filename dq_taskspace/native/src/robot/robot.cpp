// Pinocchio calls of the compiled step: see robot.hpp. The only file of the core that includes
// Pinocchio (compile time: every other file sees only robot.hpp).
#include "robot/robot.hpp"

#include "geometry/dualquat.hpp"

#include <stdexcept>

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
  double sink = 0.0;     // pinocchio_calls' results, so that they are computed

  // the kinematics and dynamics of state(): M (upper triangle), nle, oMi, v, a (of q̈ = 0), J
  void terms(const Eigen::Map<const Vec>& q, const Eigen::Map<const Vec>& v) {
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
  impl_->model.loadFromString(model_text);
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
  J.topRows(3) = Jp.bottomRows(3);
  J.bottomRows(3) = Jp.topRows(3);
  frame_motion(m, d, fid, twist, jdqd);
  M = d.M;  // Pinocchio fills the upper triangle
  M.triangularView<Eigen::StrictlyLower>() = d.M.transpose();
  h = d.nle;
}

void RobotTerms::pinocchio_calls(const double* q, const double* v, int which) {
  auto& m = impl_->model;
  auto& d = impl_->data;
  const auto fid = impl_->fid;
  Eigen::Map<const Vec> qm(q, m.nq), vm(v, m.nv);
  if (which == COMPUTE_ALL_TERMS) pinocchio::computeAllTerms(m, d, qm, vm);
  else impl_->terms(qm, vm);
  pinocchio::updateFramePlacement(m, d, fid);
  pinocchio::getFrameJacobian(m, d, fid, pinocchio::LOCAL, impl_->Jp);
  const pinocchio::Motion vel = pinocchio::getFrameVelocity(m, d, fid, pinocchio::LOCAL);
  const pinocchio::Motion acc = pinocchio::getFrameAcceleration(m, d, fid, pinocchio::LOCAL);
  impl_->sink += vel.linear()[0] + acc.linear()[0] + impl_->Jp(0, 0);  // the results are used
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
