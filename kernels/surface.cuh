// Launchers of the surface-particle extraction (paper 4.1) and the neighbour statistics; both
// reuse the block list and the shared-memory staging of the density pass.
#pragma once

#include <cuda_runtime.h>

#include <cstddef>
#include <cstdint>

#include "blocks.cuh"
#include "forces.cuh"
#include "params.cuh"
#include "sort_keys.cuh"

namespace sph {

// flags[i] = 1 for fluid particles on the surface (isSurface), else 0.
void launchSurfaceFlags(const DeviceParticles& d, const DeviceNeighbours& nb,
                        uint32_t num_pieces, int threads, const PhysicsParams& phys,
                        const SurfaceParams& surf, uint8_t* flags, cudaStream_t stream);

std::size_t compactTempBytes(uint32_t n);

// out = the indices i with flags[i] != 0, ascending; *d_count (device) = how many.
void launchCompactFlagged(void* temp, std::size_t temp_bytes, const uint8_t* flags, uint32_t n,
                          uint32_t* out, int* d_count, cudaStream_t stream);

// scalars->neighbours += neighbours within R (self excluded) and scalars->candidates +=
// particles in the 27 blocks, summed over fluid particles (reset them before).
void launchNeighbourStats(const DeviceParticles& d, const DeviceNeighbours& nb,
                          uint32_t num_pieces, int threads, const PhysicsParams& phys,
                          DeviceScalars* scalars, cudaStream_t stream);

}  // namespace sph
