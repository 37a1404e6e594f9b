// The end effector's motion at the full simulation rate (dq_taskspace/sim/motion.py, the same
// rule with the same constants, given by Python): the path length Σ|t_k − t_{k−1}| [m] over every
// simulation step, and the swept volume's keyframes: the first pose, each pose at least step_m
// [m] from the last keyframe or turned at least step_rad [rad] from it (|q_key · q| <
// cos(step_rad / 2)), and the final pose. Poses: unit dual quaternions [q; q°], t the base-frame
// translation (given by the caller).
#pragma once

#include <cmath>
#include <vector>

namespace dqt {

struct MotionTrack {
  double step2 = 1e-6, cos_half = 1.0;
  double path = 0.0;
  std::vector<double> keys;  // K × 8, row-major
  double last_t[3] = {0, 0, 0}, key_t[3] = {0, 0, 0}, key_q[4] = {1, 0, 0, 0}, last_x[8] = {};
  bool started = false, last_kept = false;

  void set_steps(double step_m, double step_rad) {
    step2 = step_m * step_m;
    cos_half = std::cos(0.5 * step_rad);
  }
  void reset() {
    path = 0.0;
    keys.clear();
    started = last_kept = false;
  }
  void keep(const double* x, const double* t) {
    keys.insert(keys.end(), x, x + 8);
    for (int i = 0; i < 3; ++i) key_t[i] = t[i];
    for (int i = 0; i < 4; ++i) key_q[i] = x[i];
    last_kept = true;
  }
  // the pose x (8) and its translation t (3) of the next simulation step
  void add(const double* x, const double* t) {
    for (int i = 0; i < 8; ++i) last_x[i] = x[i];
    if (!started) {
      started = true;
      for (int i = 0; i < 3; ++i) last_t[i] = t[i];
      keep(x, t);
      return;
    }
    double d2 = 0.0, k2 = 0.0, dot = 0.0;
    for (int i = 0; i < 3; ++i) {
      d2 += (t[i] - last_t[i]) * (t[i] - last_t[i]);
      k2 += (t[i] - key_t[i]) * (t[i] - key_t[i]);
      last_t[i] = t[i];
    }
    for (int i = 0; i < 4; ++i) dot += key_q[i] * x[i];
    path += std::sqrt(d2);
    if (k2 >= step2 || std::abs(dot) < cos_half) {
      keep(x, t);
    } else {
      last_kept = false;
    }
  }
  // the keyframes with the final pose (call once, after the last add)
  void finish() {
    if (started && !last_kept) keys.insert(keys.end(), last_x, last_x + 8);
    last_kept = true;
  }
};

}  // namespace dqt
