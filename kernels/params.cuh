// The small POD of everything the per-particle kernels need; built once from the scene.
#pragma once

#include <cmath>

#include "collision.cuh"
#include "common.cuh"
#include "eos.cuh"
#include "morton.cuh"
#include "smoothing.cuh"

namespace sph {

// How WCSPH fluid densities evolve (sph.density, sph.density_diffusion; density_rate.cuh): by
// summation, or by the continuity equation with no, Molteni's or Fourtakas's density diffusion.
// A template parameter of the force loops, so a scene without a term does not compute it.
enum class DensityRate : int { kSummation = 0, kContinuity = 1, kMolteni = 2, kFourtakas = 3 };

// The density with which wall particles enter the fluid density sum (sph.wall_density;
// pair_terms.cuh, extrapolatedWallDensity): the rest density of their mass (the paper's), or the
// fluid particle's own density continued to them by the hydrostatic gradient. A template
// parameter of the density loops, so the default loop is the one it was.
enum class WallDensity : int { kRest = 0, kExtrapolated = 1 };

// Particle shifting (sph.shifting; kernels/shifting.cuh).
enum class Shifting : int { kNone = 0, kFickian = 1 };

struct PhysicsParams {
  float h;            // smoothing length (m); support radius R = 2h
  float support2;     // R^2
  TaitEos eos;
  float c0;           // speed of sound (m/s)
  float alpha;        // Monaghan artificial viscosity coefficient (0: off)
  float visc_eps;     // 0.01 h^2, keeps the viscosity term finite at r -> 0
  Vec3 gravity;       // m/s^2
  Vec3 domain_min;    // particles outside [domain_min, domain_max] have escaped
  Vec3 domain_max;
  float density_max;  // guard band for density (kg/m^3)
  float density_min;
  KernelType kernel;
  GridParams grid;
  CollisionParams walls;  // container and obstacle boxes
  DensityRate density_rate;  // kSummation (0, the paper) unless sph.density = "continuity"
  float diffusion;           // 2 delta h c0 (kg/m^3 per s per unit psi; density_rate.cuh)
  Vec3 hydrostatic_drho;     // rho0 g / c0^2 (kg/m^4): the hydrostatic density gradient
  uint32_t outflow_remove;  // domain.outflow = "remove": fluid outside the domain leaves the run
  WallDensity wall_density;  // kRest (0, the paper) unless sph.wall_density = "extrapolated"
  Shifting shifting;         // kNone (0, the paper) unless sph.shifting = "fickian"
  float shift_coefficient;   // A of D = A h |v| dt (Lind et al. 2012), times h (m)
  float shift_inv_w_dx;      // 1 / W(dx): the anti-clumping term of Sun et al. 2017
  float shift_divergence;    // div r at or above which a particle shifts (1)
};

// Outside [domain_min, domain_max]: the escape guard's test, and what domain.outflow = "remove"
// takes out of the run (the distribution stages drop such fluid particles).
SPH_HD bool outsideDomain(const PhysicsParams& P, float x, float y, float z) {
  return x < P.domain_min.x || y < P.domain_min.y || z < P.domain_min.z || x > P.domain_max.x ||
         y > P.domain_max.y || z > P.domain_max.z;
}

SPH_HD bool finiteValue(float v) {
#if defined(__CUDA_ARCH__)
  return isfinite(v);
#else
  return std::isfinite(v);
#endif
}

// The guards of a fluid particle after integration (both backends): StatusBits for a
// non-finite position, velocity or density; a position outside the domain (escaped; not with
// domain.outflow = "remove": the particle leaves the run at the next redistribution); a density
// outside [density_min, density_max].
SPH_HD uint32_t guardFlags(const PhysicsParams& P, Vec3 x, Vec3 v, float rho) {
  if (!finiteValue(x.x) || !finiteValue(x.y) || !finiteValue(x.z) || !finiteValue(v.x) ||
      !finiteValue(v.y) || !finiteValue(v.z) || !finiteValue(rho))
    return kStatusNaN;
  uint32_t f = 0;
  if (!P.outflow_remove && outsideDomain(P, x.x, x.y, x.z)) f |= kStatusEscaped;
  if (rho > P.density_max || rho < P.density_min) f |= kStatusDensity;
  return f;
}

// Surface-particle thresholds (paper 4.1).
struct SurfaceParams {
  float com_threshold;  // |x_i - x_cm| / h above which a particle is on the surface
  int min_neighbours;   // fewer fluid neighbours than this: on the surface
};

}  // namespace sph
