// Pinocchio calls of the collision spheres: see collision.hpp.
#include "robot/collision.hpp"

#include <stdexcept>

#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>

namespace dqt {

struct SphereKinematics::Impl {
  pinocchio::Model model;
  pinocchio::Data data;
  std::vector<pinocchio::FrameIndex> fids;
  Eigen::VectorXd zero;
  Eigen::Matrix<double, 6, Eigen::Dynamic> Jf;
};

SphereKinematics::SphereKinematics(const std::string& model_text, const std::vector<int>& frame_ids)
    : impl_(new Impl) {
  impl_->model.loadFromString(model_text);
  for (int f : frame_ids) {
    if (f < 0 || f >= static_cast<int>(impl_->model.nframes))
      throw std::invalid_argument("sphere frame id " + std::to_string(f) + " out of range");
    impl_->fids.push_back(static_cast<pinocchio::FrameIndex>(f));
  }
  impl_->data = pinocchio::Data(impl_->model);
  impl_->zero = Eigen::VectorXd::Zero(impl_->model.nv);
  impl_->Jf = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, impl_->model.nv);
}

SphereKinematics::~SphereKinematics() = default;

int SphereKinematics::count() const { return static_cast<int>(impl_->fids.size()); }
int SphereKinematics::nv() const { return impl_->model.nv; }

void SphereKinematics::compute(const double* q, const double* v, double* p, double* pdot, double* J, double* b) {
  const pinocchio::Model& m = impl_->model;
  pinocchio::Data& d = impl_->data;
  const int nv = m.nv;
  Eigen::Map<const Eigen::VectorXd> qm(q, m.nq), vm(v, nv);
  pinocchio::computeJointJacobians(m, d, qm);
  pinocchio::forwardKinematics(m, d, qm, vm, impl_->zero);
  const auto lwa = pinocchio::LOCAL_WORLD_ALIGNED;
  for (std::size_t i = 0; i < impl_->fids.size(); ++i) {
    const pinocchio::FrameIndex f = impl_->fids[i];
    const pinocchio::SE3& T = pinocchio::updateFramePlacement(m, d, f);
    impl_->Jf.setZero();
    pinocchio::getFrameJacobian(m, d, f, lwa, impl_->Jf);
    const pinocchio::Motion vel = pinocchio::getFrameVelocity(m, d, f, lwa);
    const pinocchio::Motion acc = pinocchio::getFrameClassicalAcceleration(m, d, f, lwa);
    double* Ji = J + 3 * nv * i;
    for (int r = 0; r < 3; ++r) {
      p[3 * i + r] = T.translation()[r];
      pdot[3 * i + r] = vel.linear()[r];
      b[3 * i + r] = acc.linear()[r];
      for (int c = 0; c < nv; ++c) Ji[r * nv + c] = impl_->Jf(r, c);
    }
  }
}

}  // namespace dqt
