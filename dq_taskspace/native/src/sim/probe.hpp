// The per-control-step probe of a native closed loop (StepProbe).
#pragma once

#include <cstdint>
#include <vector>

#include "common.hpp"

namespace dqt {

// Per control step of a simulate (jobs/compare.py _StepProbe, its Python twin): the time, whether
// the QP fell back or had a torque or joint-limit row active, the demand |a*| and the miss
// |J q̈ + J̇ q̇ − a*| of the body-twist derivative (LOCAL, the controller's model) [rad/s², m/s²].
// Sized once before the loop (no allocation in it).
struct StepProbe {
  std::vector<double> t, demand, miss;
  std::vector<uint8_t> active;
  long n = 0;

  void reset(long capacity) {
    t.assign(capacity, NaN);
    demand.assign(capacity, 0.0);
    miss.assign(capacity, 0.0);
    active.assign(capacity, 0);
    n = 0;
  }

  void record(double tk, const double* o, const Layout& L, const Mat& J, const double* jdqd) {
    if (n >= static_cast<long>(t.size())) return;
    const double* os = o + L.scalars;
    const double* a = o + L.accel;
    const double* qdd = o + L.qdd;
    double dd = 0.0, mm = 0.0;
    for (int i = 0; i < 6; ++i) {
      double s = 0.0;
      for (Eigen::Index j = 0; j < J.cols(); ++j) s += J(i, j) * qdd[j];
      const double d = (s + jdqd[i]) - a[i];
      dd += a[i] * a[i];
      mm += d * d;
    }
    t[n] = tk;
    active[n] = (os[S_FALLBACK] != 0.0 || os[S_ACTIVE_TORQUE] != 0.0 || os[S_ACTIVE_JOINT] != 0.0) ? 1 : 0;
    demand[n] = std::sqrt(dd);
    miss[n] = std::sqrt(mm);
    ++n;
  }
};

}  // namespace dqt
