// The MuJoCo plant (sim/mujoco_model.py writes its MJCF): MuJoCo's C library of the mujoco
// wheel, loaded with dlopen at run time (the module does not link it: the MuJoCo plant is an
// optional extra), the model compiled from the MJCF text, one mj_step per plant timestep.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/plant.hpp"

struct mjModel_;
struct mjData_;

namespace dqt {

// Arm-obstacle contacts seen after the plant's steps (geoms with contype 0 are obstacles).
struct ContactStats {
  long steps = 0;                 // plant steps with at least one arm-obstacle contact
  double max_force_n = 0.0;       // largest normal force of one contact [N]
  std::vector<uint8_t> bodies;    // (nbody) 1 where a body of the arm touched an obstacle
  void clear() {
    steps = 0;
    max_force_n = 0.0;
    std::fill(bodies.begin(), bodies.end(), 0);
  }
};

class MujocoPlant final : public Plant {
 public:
  // library: the path of libmujoco.so of the mujoco wheel; mjcf: the model's XML text.
  MujocoPlant(const std::string& library, const std::string& mjcf);
  ~MujocoPlant() override;
  MujocoPlant(const MujocoPlant&) = delete;
  MujocoPlant& operator=(const MujocoPlant&) = delete;

  int nq() const override;
  int nv() const override;
  void reset(const double* q, const double* v) override;
  const double* q() const override;
  const double* v() const override;
  bool apply(const double* tau, double period) override;

  double timestep() const;
  int nbody() const;
  std::string body_name(int body) const;
  const ContactStats& contacts() const { return contacts_; }
  void clear_contacts() { contacts_.clear(); }
  // M(q) (nv x nv, row-major) and the bias forces h(q, v) (nv) at the current state
  void dynamics(double* M, double* h);

  struct Api;  // MuJoCo's functions, looked up once (mujoco_plant.cpp)

 private:
  const Api* api_;
  mjModel_* m_ = nullptr;
  mjData_* d_ = nullptr;
  ContactStats contacts_;
  void record_contacts();
};

}  // namespace dqt
