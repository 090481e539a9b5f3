// The small POD of everything the per-particle kernels need; built once from the scene.
#pragma once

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
};

// Surface-particle thresholds (paper 4.1).
struct SurfaceParams {
  float com_threshold;  // |x_i - x_cm| / h above which a particle is on the surface
  int min_neighbours;   // fewer fluid neighbours than this: on the surface
};

}  // namespace sph
