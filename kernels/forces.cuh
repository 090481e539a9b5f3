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
  unsigned long long staged;     // candidates the traversal staged (after pruning)
  uint32_t rho_err;    // PCISPH: bits of the max relative compression over fluid
  uint32_t pad2;
};

#if defined(__CUDACC__)
// The block maxima of |v|^2 and |a|^2 of a force pass (WCSPH and PCISPH): in shared memory, then
// one global atomic per block; deterministic, since a maximum does not depend on the order. NaN
// is skipped (as std::max in the CPU reduction skips it), +inf is kept. `s` is a 2-word array in
// shared memory: reset() before the block's barrier, add() per fluid particle, flush() by every
// thread (it synchronises).
struct MotionMaxima {
  uint32_t* s;
  DeviceScalars* scalars;
  __device__ __forceinline__ void reset() {
    if (threadIdx.x == 0) s[0] = s[1] = 0u;
  }
  __device__ __forceinline__ void add(float v2, float a2) {
    if (v2 >= 0.0f) atomicMax(&s[0], __float_as_uint(v2));
    if (a2 >= 0.0f) atomicMax(&s[1], __float_as_uint(a2));
  }
  __device__ __forceinline__ void flush() {
    __syncthreads();
    if (threadIdx.x == 0) {
      if (s[0]) atomicMax(&scalars->vmax2, s[0]);
      if (s[1]) atomicMax(&scalars->amax2, s[1]);
    }
  }
};
#endif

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
