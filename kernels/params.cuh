// The small POD of everything the per-particle kernels need; built once from the scene.
#pragma once

#include "collision.cuh"
#include "common.cuh"
#include "eos.cuh"
#include "morton.cuh"
#include "smoothing.cuh"

namespace sph {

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
};

// Surface-particle thresholds (paper 4.1).
struct SurfaceParams {
  float com_threshold;  // |x_i - x_cm| / h above which a particle is on the surface
  int min_neighbours;   // fewer fluid neighbours than this: on the surface
};

}  // namespace sph
