// The plant of a closed loop (sim/plant.py's Plant, the interface both simulators implement):
// reset to a state, read the measured state, apply a torque for one control period. A real
// robot's 1 kHz loop fits the same three calls (libfranka: readOnce -> torques -> writeOnce).
#pragma once

namespace dqt {

class Plant {
 public:
  virtual ~Plant() = default;
  virtual int nq() const = 0;
  virtual int nv() const = 0;
  // the state (q [rad], v [rad/s]) the plant starts from, at rest or moving
  virtual void reset(const double* q, const double* v) = 0;
  // the true joint positions and velocities now (owned by the plant; valid until the next call)
  virtual const double* q() const = 0;
  virtual const double* v() const = 0;
  // hold the joint torque tau [N·m] (nv) for `period` seconds (a whole number of the plant's
  // own steps); false when the state left the finite numbers
  virtual bool apply(const double* tau, double period) = 0;
};

}  // namespace dqt
