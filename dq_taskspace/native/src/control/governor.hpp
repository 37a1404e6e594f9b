// The reference governor (control/controller.py TaskSpaceController._govern) and its
// posture-weight filter. When the last step's error exceeded 0.9 of a bound (max_position_error
// [m], max_rotation_error [rad]; ∞: off), the reference is pulled back along the screw from the
// pose x towards x_d, x_g = sclerp(x, x_d, s) = x ∘ exp(s log(x* ∘ x_d)), s the largest that keeps
// both errors within their bounds, and the reference's twist and its derivative are zero. The
// filter g ∈ [0, 1] (time constant governor_time_constant [s]) scales the posture weight by
// 1 + (governed_posture_scale − 1) g.
#pragma once

#include <algorithm>

#include "common.hpp"

namespace dqt {

struct Governor {
  double max_p = INF, max_r = INF, trig_p = INF, trig_r = INF, scale = 100.0, tc = 0.1;
  double g = 0.0;  // the filter
  long governed_steps = 0;

  void configure(double max_position_error, double max_rotation_error, double posture_scale, double time_constant) {
    max_p = max_position_error;
    max_r = max_rotation_error;
    trig_p = std::isinf(max_p) ? INF : 0.9 * max_p;
    trig_r = std::isinf(max_r) ? INF : 0.9 * max_r;
    scale = posture_scale;
    tc = time_constant;
  }
  void reset() {
    g = 0.0;
    governed_steps = 0;
  }
  // whether the last step's errors call for the governor
  bool triggered(double pos_err, double rot_err) const { return pos_err > trig_p || rot_err > trig_r; }
  // x_g for the pose x and the reference xd_in: true when it saturates (x_g written)
  bool govern(const double* x, const double* xd_in, double* xg);
  // the filter's step of dt [s] towards governed (0 or 1)
  void filter(bool governed, double dt) {
    const double flag = governed ? 1.0 : 0.0;
    if (g != 0.0 || governed) {
      g += (flag - g) * (tc == 0.0 ? 1.0 : std::min(1.0, dt / tc));
      if (g < 1e-6) g = 0.0;
    }
  }
  // the posture weight's scale of this step
  double posture_scale() const { return g != 0.0 ? 1.0 + (scale - 1.0) * g : 1.0; }
};

}  // namespace dqt
