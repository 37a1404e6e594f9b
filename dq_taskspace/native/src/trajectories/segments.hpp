// The segmented reference of a scenario (trajectories/segments.py): pieces placed end to end, each
// a reference of its own local time t − start, and the straight-line piece (StraightLine).
//
// A piece is one of the Cartesian kinds of trajectories/trajectory.hpp (pose: a move along the
// screw, or a hold = a pose step to the start pose; circle and figure8 with their ramp-out and
// stop) or a StraightLine. Before t = 0 the reference is the start pose at rest; from the end
// of the last piece on, its end pose at rest; in between, the piece with the largest start
// <= t (bisect_right − 1, as SegmentedTrajectory.index).
#pragma once

#include <vector>

#include "common.hpp"
#include "trajectories/trajectory.hpp"

namespace dqt {

// StraightLine: t(s) = t₀ + s Δ, q(s) = q₀ ∘ exp(½ s φ), s = min_jerk(t / T); body twist
// ω = ṡ φ, v = R(s)ᵀ Δ ṡ; derivative ω̇ = s̈ φ, v̇ = R(s)ᵀ Δ s̈ − ω × v (segments.py, the
// formulas of StraightLine._sample for one time, in its order of operations)
struct StraightLine {
  double T = 1.0;
  double q0[4] = {1.0, 0.0, 0.0, 0.0}, phi[3] = {}, t0[3] = {}, delta[3] = {};
  void eval(double t, double* x8, double* tw, double* dtw) const;
};

struct SegmentPiece {
  double start = 0.0, end = 0.0;  // [s], global time
  bool straight = false;          // a StraightLine (else `traj`)
  Trajectory traj;
  StraightLine line;
};

// the reference source of TRAJ_SOURCE (trajectory.hpp's extension point)
struct Segments : public ReferenceSource {
  double x0[8] = {}, xend[8] = {};  // the start pose and the last piece's end pose
  std::vector<SegmentPiece> pieces;
  std::vector<double> starts;       // pieces[i].start, for the bisection
  double end() const { return pieces.empty() ? 0.0 : pieces.back().end; }
  int index(double t) const;        // SegmentedTrajectory.index
  void eval(double t, double* x8, double* tw, double* dtw) override;
};

}  // namespace dqt
