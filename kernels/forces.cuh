// Launchers of stages 5-6 (paper 3.3, Figure 4): accelerations over the staged neighbours with
// the block maxima of |v|^2 and |a|^2, then symplectic Euler with the guards.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

#include "blocks.cuh"
#include "params.cuh"
#include "sort_keys.cuh"

namespace sph {

// Device scalars written by the kernels (one small allocation, zeroed per use).
struct DeviceScalars {
  uint32_t status;     // StatusBits OR-ed over all particles
  uint32_t first_bad;  // lowest sorted index with a flag (0xFFFFFFFF: none)
  uint32_t vmax2;      // bits of max |v|^2 over fluid (positive floats order as integers)
  uint32_t amax2;      // bits of max |a|^2 over fluid
  int num_blocks;      // block list sizes
  int num_pieces;
  int num_selected;    // surface compaction
  int pad;
  unsigned long long neighbours;  // neighbour statistics (integer sums: order-independent)
  unsigned long long candidates;
  uint32_t rho_err;    // PCISPH: bits of the max relative compression over fluid
  uint32_t pad2;
};

// acc[i] = acceleration of fluid particle i (0 for boundary); atomically raises
// scalars->vmax2 / amax2 (reset them before). shift (sph.shifting = "fickian", else nullptr):
// shift[i] = (the concentration gradient i shifts down, 0) of shifting.cuh, 0 for walls and at
// the free surface.
void launchForces(const DeviceParticles& d, float4* acc, const DeviceNeighbours& nb,
                  uint32_t num_pieces, int threads, const PhysicsParams& phys,
                  DeviceScalars* scalars, cudaStream_t stream, int tpp = 1,
                  float4* shift = nullptr);

// v += dt a; x += dt v and wall collisions for fluid particles (integrateParticle; with shift,
// the shift of launchForces too: integrateShiftedParticle), then the guards (NaN/inf, escaped,
// density band): scalars->status |= flags, scalars->first_bad = min(index) (reset them before).
void launchIntegrate(const DeviceParticles& d, const float4* acc, uint32_t n, float dt,
                     const PhysicsParams& phys, DeviceScalars* scalars, cudaStream_t stream,
                     const float4* shift = nullptr);

}  // namespace sph
