// The free rigid body (sim/rigid_body.py simulate, scheme "cg2", no planar mask, every step
// recorded): 2 ẋ = x ∘ ω̂, ω̂̇ = a(t, x, ω̂) the law's output, Crouch–Grossman with Heun's
// tableau, products on the right (body twists), no renormalisation:
//   K1 = a(t, x, w);  W2 = w + h K1;  K2 = a(t + h, x ∘ exp(½h w) ∘ exp(½h w), W2)
//   x ← x ∘ exp(½h w) ∘ exp(½h W2);   w ← w + ½h (K1 + K2)
// Writes rows 0..n_steps (t, x, w, a = K1 or the last a, x_d); returns n_steps + 1, or −(k+1)
// when the state left the finite numbers at step k.
#pragma once

namespace dqt {

struct Law;
struct Trajectory;

long rigid_simulate(Law& law, const Trajectory& traj, const double* x0, const double* w0, long n_steps, double dt,
                    double* L_t, double* L_x, double* L_w, double* L_a, double* L_xr);

}  // namespace dqt
