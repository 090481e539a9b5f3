// Scene building: fluid blocks, container walls and obstacles become particles on a lattice of
// the scene's spacing; the physical constants become the kernels' PhysicsParams.
#pragma once

#include <string>

#include "core/config.h"
#include "core/emitters.h"
#include "core/particle_store.h"
#include "core/scene_config.h"
#include "params.cuh"

namespace sph {

struct Scene {
  SceneConfig cfg;
  ParticleStore particles;  // fluid first, then boundary; boundary masses set by the solver
  PhysicsParams phys{};
  SurfaceParams surf{};
  std::size_t n_fluid = 0, n_boundary = 0;
  double fluid_mass = 0;    // kg per fluid particle
  double fluid_height = 0;  // m, tallest fluid block (sets the default max speed)
  double max_speed = 0;     // m/s, expected maximum speed
  std::vector<NozzleLattice> nozzles;  // one per cfg.emitters[i] (core/emitters.h)
};

// Lattice sites of spacing dx in [lo, hi) (first at lo + dx/2): what a fluid block holds along
// one side.
long long latticeCount(double lo, double hi, double dx);

// Throws ConfigError (naming the offending scene key) when the geometry is impossible.
Scene buildScene(const SceneConfig& cfg);

// The virtual 1024^3 grid over the domain with blocks exactly one support radius wide where the
// domain allows it (paper 3.1: "support radius close to a power of two on the grid").
GridParams makeGrid(const Vec3d& domain_min, const Vec3d& domain_max, double support);

// Sum of W over an infinite cubic lattice of the given spacing (used to set the particle mass
// so that the rest lattice has exactly the rest density).
double latticeKernelSum(KernelType kernel, double h, double spacing);

KernelType kernelFromName(const std::string& name);

}  // namespace sph
