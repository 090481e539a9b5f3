// How the density of WCSPH fluid particles evolves (sph.density, sph.density_diffusion), shared
// by the CPU backend and the CUDA force kernel (a sibling of pair_terms.cuh, which combines it
// with the acceleration in pairRatesT).
//
//   summation   rho_i = sum_j m_j W_ij from the positions, every step (the paper, the default).
//   continuity  drho_i/dt = sum_j m_j (v_i - v_j) . grad_i W_ij over fluid and wall neighbours
//               (Monaghan 1992; walls with velocity 0 and their mass psi_b), plus the density
//               diffusion term D_i if chosen, integrated in the fluid density pass of the next
//               step: rho^{n+1} = rho^n + dt_n drho/dt(x^{n+1}, v^{n+1}, rho^n), i.e. after the
//               velocities and positions, the order v, x, rho of symplectic Euler. Advancing rho
//               with the velocities of the start of the step instead (in the force pass) makes
//               the acoustic exchange between v and rho a forward-Euler one, which grows: on the
//               hydrostatic tank at dx = 2 cm it reached 1.1 m/s within 0.5 s.
//
// Why density diffusion comes with the continuity equation: a summation density is a function of
// the positions alone, rebuilt every step, so there is no density rate to which a diffusive flux
// could be added (smoothing it would be a filter such as Shepard's, not delta-SPH). The delta-SPH
// terms of Molteni & Colagrossi 2009 and Fourtakas et al. 2019 are terms of the continuity
// equation, and they are what this file implements:
//   D_i = 2 delta h c0 sum_{j fluid} psi_ij (-F_ij) V_j,   grad_i W_ij = F_ij r_ij (F <= 0),
// with (-F_ij) = r_ji . grad_i W_ij / |r_ij|^2, V_j = m_j / rho_j, delta = the scene's
// sph.density_diffusion_coefficient, and
//   molteni    psi_ij = rho_j - rho_i                  (Molteni & Colagrossi 2009)
//   fourtakas  psi_ij = rho_j - rho_i - rho^H_ji,  rho^H_ji = rho0 g . (x_j - x_i) / c0^2
//              (Fourtakas et al. 2019: only the dynamic density, total minus hydrostatic,
//              diffuses, so water at rest, stratified by its own weight, has no diffusive flux;
//              Molteni's term pulls the density of the particles next to the walls and the free
//              surface, whose neighbourhoods are one-sided, towards that of the layers beside
//              them). Their rho^H = rho0 ((1 + rho0 g z_ji / B)^(1/gamma) - 1) is used here to
//              first order in x = rho0 g z_ji / B (B = rho0 c0^2 / gamma), whose relative error is
//              about (1 - 1/gamma) x / 2: over a support radius x <= 2 gamma g h / c0^2, which
//              is gamma h / (100 H) at c0 = 10 sqrt(2 g H) (0.004 for h = 1.2 cm, H = 0.2 m:
//              an error of 0.2%).
//              The linear form is exactly antisymmetric in i and j and costs no powf per pair.
// D_i runs over fluid neighbours only: wall particles carry no evolved density (theirs is the
// Adami extrapolation, recomputed every step), so a flux into them would create or destroy fluid
// mass. Among fluid pairs V_i psi_ij F_ij V_j is antisymmetric, so sum_i V_i D_i = 0: the term
// moves density between particles and conserves sum_i V_i rho_i to rounding.
#pragma once

#include "common.cuh"
#include "params.cuh"

namespace sph {

// Whether the density is evolved by the continuity equation (else: summation).
SPH_HD bool continuityDensity(DensityRate r) { return r != DensityRate::kSummation; }
SPH_HD bool diffusesDensity(DensityRate r) {
  return r == DensityRate::kMolteni || r == DensityRate::kFourtakas;
}

// The density diffusion term of one pair (fluid i, fluid j), the part of D_i above from j:
// r = x_i - x_j, g = F_ij (the kernel's gradFactor), rho_i, rho_j and V_j = m_j / rho_j.
template <DensityRate kRate>
SPH_HD float pairDensityDiffusion(const PhysicsParams& P, Vec3 r, float g, float rho_i,
                                  float rho_j, float v_j) {
  float psi = rho_j - rho_i;
  // - rho^H_ji = - rho0 g . (x_j - x_i) / c0^2 = + (rho0 g / c0^2) . r
  if (kRate == DensityRate::kFourtakas) psi += dot(P.hydrostatic_drho, r);
  return P.diffusion * psi * (-g) * v_j;
}

// drho_i/dt from neighbour j (continuity + diffusion), given r = x_i - x_j within the support and
// g = F_ij = the kernel's gradFactor(|r|^2). The self pair (r = 0) gives 0. fluid_j: j is a fluid
// particle (walls take no part in the diffusion); v_j is 0 for walls.
template <DensityRate kRate>
SPH_HD float pairDensityRate(const PhysicsParams& P, Vec3 v_i, float rho_i, Vec3 r, float g,
                             Vec3 v_j, float m_j, float rho_j, bool fluid_j) {
  float d = m_j * g * dot(v_i - v_j, r);  // m_j (v_i - v_j) . grad_i W_ij
  if (diffusesDensity(kRate) && fluid_j)
    d += pairDensityDiffusion<kRate>(P, r, g, rho_i, rho_j, m_j / rho_j);
  return d;
}

// The time integration of the density (see "continuity" above for when).
SPH_HD float integrateDensity(float rho, float drho_dt, float dt) { return rho + dt * drho_dt; }

}  // namespace sph
