// Launcher of stage 4 (paper 3.3, Figure 4): density and Tait pressure per particle, one CUDA
// block of N threads per piece of B', neighbours staged through shared memory.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

#include "blocks.cuh"
#include "params.cuh"
#include "sort_keys.cuh"

namespace sph {

// rhop[i] = (rho_i, p_i) for fluid particles; (rho0, 0) for boundary particles.
// threads = N (the piece size bound); num_pieces CUDA blocks.
void launchDensity(const DeviceParticles& d, const DeviceNeighbours& nb, uint32_t num_pieces,
                   int threads, const PhysicsParams& phys, cudaStream_t stream);

}  // namespace sph
