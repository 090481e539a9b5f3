// Particle shifting (sph.shifting = "fickian"), shared by the CPU backend and the CUDA kernels.
#pragma once

#include "common.cuh"
#include "params.cuh"

namespace sph {

struct ShiftSums {
  Vec3 grad_c{0.0f, 0.0f, 0.0f};  // sum_j V_j (1 + R (W_ij / W(dx))^4) grad_i W_ij
  float div_r = 0.0f;             // - sum_j V_j r_ij . grad_i W_ij
};

// Neighbour j (fluid or wall; the self pair gives 0) of fluid particle i: r = x_i - x_j within
// the support, g = gradFactor(r2).
template <class Kernel>
SPH_HD void shiftingTerm(const Kernel& k, const PhysicsParams& P, ShiftSums& acc, Vec3 r,
                         float r2, float g, float m_j) {
  const float v = m_j * P.eos.inv_rho0;
  const float w = k.W(r2) * P.shift_inv_w_dx, w2 = w * w;
  acc.grad_c += (v * g * (1.0f + 0.2f * w2 * w2)) * r;
  acc.div_r -= v * g * r2;
}

// The concentration gradient a particle shifts down, kept (for the integration) where its
// support is full; zero at the free surface.
SPH_HD Vec3 shiftGradient(const PhysicsParams& P, const ShiftSums& acc) {
  return acc.div_r >= P.shift_divergence ? acc.grad_c : Vec3{0.0f, 0.0f, 0.0f};
}

// Symplectic Euler with the shift: x += dt v - A h |v| dt grad C, then wall collisions.
SPH_HD void integrateShiftedParticle(const PhysicsParams& P, float dt, Vec3 a, Vec3 grad_c,
                                     Vec3& x, Vec3& v) {
  v = v + dt * a;
  const Vec3 x_old = x;
  const float d = P.shift_coefficient * SPH_SQRTF(norm2(v)) * dt;
  x = x + dt * v + (-d) * grad_c;
  collide(P.walls, x_old, x, v);
}

}  // namespace sph
