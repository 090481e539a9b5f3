// Per-pair SPH terms shared by the CPU and CUDA backends (paper section 3, Figure 4).
#pragma once

#include "common.cuh"
#include "params.cuh"

namespace sph {

// Density pass: rho_i = sum_j m_j W(r_ij) over fluid and boundary neighbours, self included.
// Boundary particles carry psi_b = rho0 V_b as their mass (Akinci et al. 2012, eq. 4).
template <class Kernel>
SPH_HD float densityTerm(const Kernel& k, float m_j, float r2) {
  return m_j * k.W(r2);
}

// Wall pressure (Adami, Hu & Adams 2012, eq. 27) for a static boundary particle b, accumulated
// over its fluid neighbours f:  p_b = (sum_f p_f W_bf + g . sum_f rho_f (r_b - r_f) W_bf) / sum_f W_bf.
// The wall thus continues the fluid's pressure field with its hydrostatic gradient, and takes
// part in the force pass like a fluid particle with that pressure (and the density the equation
// of state gives for it).
struct WallSums {
  float pw = 0.0f, rg = 0.0f, w = 0.0f;
};

template <class Kernel>
SPH_HD void wallPressureTerm(const Kernel& k, const PhysicsParams& P, WallSums& acc, Vec3 r_bf,
                             float r2, float p_f, float rho_f) {
  const float w = k.W(r2);
  acc.pw += p_f * w;
  acc.rg += rho_f * dot(P.gravity, r_bf) * w;
  acc.w += w;
}

SPH_HD float wallPressure(const PhysicsParams& P, const WallSums& acc) {
  if (!(acc.w > 0.0f)) return 0.0f;
  const float p = (acc.pw + acc.rg) / acc.w;
  return (P.eos.clamp_negative && p < 0.0f) ? 0.0f : p;
}

// Wall density in the fluid density sum (sph.wall_density).
// "rest" (the paper's, the default): densityTerm over every neighbour, a wall particle with its
// mass psi_b, i.e. at the rest density however compressed the water beside it is. Water at depth d
// is compressed by about g d / c0^2 (0.5% at the floor of a tank with c0 = 10 sqrt(2 g H)), so a
// fluid particle whose sum is partly a wall's reads less than the water around it.
// "extrapolated": wall particle b keeps its volume V_b = psi_b / rho0 (it does not move) and
// takes the density of fluid particle i continued to it by the hydrostatic gradient,
//   rho_b = rho_i + rho0 g . (x_b - x_i) / c0^2      (P.hydrostatic_drho = rho0 g / c0^2),
// the first-order extrapolation that mDBC (English et al. 2022, eq. 7-8) makes from a ghost node
// in the fluid, here from i itself, in density form (d rho = d p / c0^2 with the Adami pressure's
// rho g gradient). Then rho_i = F_i + sum_b V_b rho_b W_ib with F_i = sum_f m_f W_if gives
//   rho_i = (F_i + sum_b V_b W_ib drho . (x_b - x_i)) / (1 - sum_b V_b W_ib):
// the fluid sum normalised by the fluid's share of the kernel (a Shepard normalisation over the
// fluid, its deficiency measured by the wall volume, not by the fluid's own volumes), which is
// exactly F_i away from walls. It needs only positions and the static psi_b: no value from the
// wall pass, no lag, nothing new for the MPI ghosts. On the rest lattice F_i = rho0 (1 - sum V_b
// W_ib) (the wall lattice continues the fluid's), so both choices start from rho0.
struct WallDensitySums {
  float volume = 0.0f;  // sum_b V_b W_ib
  float rise = 0.0f;    // sum_b V_b W_ib drho . (x_b - x_i)
};

// Wall neighbour b of fluid particle i, r_ib = x_i - x_b within the support.
template <class Kernel>
SPH_HD void wallDensityTerm(const Kernel& k, const PhysicsParams& P, WallDensitySums& acc,
                            float psi_b, Vec3 r_ib, float r2) {
  const float vw = psi_b * P.eos.inv_rho0 * k.W(r2);
  acc.volume += vw;
  acc.rise -= vw * dot(P.hydrostatic_drho, r_ib);  // x_b - x_i = -r_ib
}

// The fluid share of the kernel below which the normalisation stops growing (a particle pushed
// deep into a wall corner; at the collision surfaces a 3-wall corner leaves about a quarter).
constexpr float kWallShareMin = 0.05f;

// rho_i from the fluid sum F_i and the wall sums ("extrapolated" above).
SPH_HD float extrapolatedWallDensity(float fluid_sum, const WallDensitySums& acc) {
  const float share = 1.0f - acc.volume;
  return (fluid_sum + acc.rise) / (share > kWallShareMin ? share : kWallShareMin);
}

// Everything about particle i that the force pass needs, computed once per particle.
struct ForceSelf {
  Vec3 x, v;
  float rho, inv_rho, p;
};

// Acceleration on fluid particle i from neighbour j:
//   pressure: -m_j (p_i + p_j) / (rho_i rho_j) grad W_ij. This is paper eq. 2 (Mueller 2003)
//   divided by rho_i but without its factor 1/2: since sum_j V_j grad W_ij -> 0, the symmetric
//   sum of (p_i + p_j) tends to grad p, so eq. 2 as printed gives only half the pressure
//   gradient (a resting column then carries twice the hydrostatic pressure; see
//   tests/validation/test_hydrostatic.cpp).
//   viscosity (Monaghan 1992 artificial viscosity): -m_j Pi_ij grad W_ij
// A boundary neighbour enters with its wall pressure and density (wallPressure above), its mass
// psi_b (Akinci et al. 2012) and zero velocity, so the same expression serves both.
// The terms a scene leaves out are absent from the compiled loop: kPressure = false gives the
// non-pressure pass of PCISPH, kViscosity = false a scene with physics.viscosity_alpha = 0 (the
// launchers dispatch once per launch, see viscosityOn). With both on this is exactly the
// WCSPH expression.
template <class Kernel, bool kPressure, bool kViscosity>
SPH_HD Vec3 pairAccelerationT(const Kernel& k, const PhysicsParams& P, const ForceSelf& i,
                              Vec3 x_j, Vec3 v_j, float m_j, float inv_rho_j, float p_j) {
  const Vec3 r = i.x - x_j;
  const float r2 = norm2(r);
  if (r2 >= P.support2) return Vec3{0.0f, 0.0f, 0.0f};
  const float g = k.gradFactor(r2);  // grad W = g * r
  float s = kPressure ? m_j * (i.p + p_j) * i.inv_rho * inv_rho_j : 0.0f;
  if (kViscosity) {
    const Vec3 v = i.v - v_j;
    const float vr = dot(v, r);
    if (vr < 0.0f) {
      const float mu = P.h * vr / (r2 + P.visc_eps);
      const float rho_bar = 2.0f / (i.inv_rho + inv_rho_j);  // harmonic mean of the two densities
      s += m_j * (-P.alpha * P.c0 * mu) / rho_bar;
    }
  }
  return (-s * g) * r;
}

// Whether the viscosity term is compiled into the force loops (alpha = 0 disables it).
SPH_HD bool viscosityOn(const PhysicsParams& P) { return P.alpha > 0.0f; }

template <class Kernel>
SPH_HD Vec3 pairAcceleration(const Kernel& k, const PhysicsParams& P, const ForceSelf& i,
                             Vec3 x_j, Vec3 v_j, float m_j, float inv_rho_j, float p_j) {
  return viscosityOn(P) ? pairAccelerationT<Kernel, true, true>(k, P, i, x_j, v_j, m_j, inv_rho_j, p_j)
                        : pairAccelerationT<Kernel, true, false>(k, P, i, x_j, v_j, m_j, inv_rho_j, p_j);
}

// Surface criterion (paper 4.1): the mass-weighted centre of mass of the fluid neighbourhood
// is far from the particle, or the particle has few fluid neighbours.
SPH_HD bool isSurface(const SurfaceParams& S, float h, Vec3 com_offset_sum, float mass_sum,
                      int neighbours) {
  if (neighbours < S.min_neighbours) return true;
  if (!(mass_sum > 0.0f)) return true;
  const Vec3 d = (1.0f / mass_sum) * com_offset_sum;
  return norm2(d) > (S.com_threshold * h) * (S.com_threshold * h);
}

}  // namespace sph
