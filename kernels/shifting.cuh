// Particle shifting (sph.shifting = "fickian"), shared by the CPU backend and the CUDA kernels.
//
// Why: with the summation density the pressure is clamped at zero (eos.clamp_negative: the kernel
// sum is deficient at the free surface), so the fluid carries no tension. Water stirred by a
// plunging jet then dilates like a loose granular pile: particles with less than rho0 in their
// support feel nothing, a skeleton of particles at rho0 carries the weight, and only gravity,
// slowly, closes the voids. The basin of tests/validation/test_water_jet.cpp stood 8-13% above
// Q t / A while filling (mean pool density 957-965 kg/m^3 against 994 settled).
// What: Fickian shifting (Lind et al. 2012, J. Comput. Phys. 231): each step a fluid
// particle moves, besides dt v, by
//   dr_i = -D grad C_i,  D = A h |v_i| dt,
//   grad C_i = sum_j V_j (1 + R (W_ij / W(dx))^4) grad_i W_ij,   V_j = m_j / rho0 (walls psi_b/rho0)
// with the anti-clumping weight of Sun et al. 2017 (the delta+-SPH shifting; R = 0.2): down
// the gradient of the particle concentration, into the voids, which
// breaks the skeleton up so that gravity closes the pool (the basin's filling excess falls to
// 2-7%, its pool density to 984-988 kg/m^3; README "Particle shifting").
// Free surface: there grad C points into the fluid, and the shift would push the particle out
// of it. A particle whose position divergence
//   div r_i = - sum_j V_j r_ij . grad_i W_ij
// (3 in a full support, about 1.5 on a flat surface; Lee et al. 2008, Lind et al. 2012) is below
// P.shift_divergence does not shift (with the normal taken from grad C itself Lind's tangential
// shift is zero too). On the rest lattice at h = 1.2 dx div r is 2.95 inside and in the second
// layer, 2.05 in the top one (tests/unit/test_shifting.cpp).
// Both sums use only the neighbours' positions and masses (which the MPI ghosts carry) in the
// force pass's order; the shift is recomputed every step (no state past the step).
#pragma once

#include "collision.cuh"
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
