// Launchers of stage 4 (paper 3.3, Figure 4): density and Tait pressure of the fluid, then the
// wall pressure of the boundary particles (Adami et al. 2012), one CUDA block of N threads per
// piece of B', neighbours staged through shared memory.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

#include "blocks.cuh"
#include "params.cuh"
#include "sort_keys.cuh"

namespace sph {

// Pass 1: rhop[i] = (rho_i, p_i) for fluid particles (kind == kFluid); others untouched.
// threads = N * tpp (N the piece size bound, tpp threads per particle, a power of two <= 32);
// num_pieces CUDA blocks. With phys.density_rate other than kSummation (sph.density =
// "continuity", density_rate.cuh) rho_i = rho_prev_i + dt drho_i/dt, the rate from the
// neighbours' rho_prev (a copy of the densities of before the pass; required then).
void launchFluidDensity(const DeviceParticles& d, const DeviceNeighbours& nb,
                        uint32_t num_pieces, int threads, const PhysicsParams& phys,
                        cudaStream_t stream, int tpp = 1, const float2* rho_prev = nullptr,
                        float dt = 0.0f);

// Pass 2 (after pass 1): rhop[b] = (eos.density(p_b), p_b) for boundary particles
// (kind == kBoundary), p_b = wallPressure over their fluid neighbours.
void launchWallPressure(const DeviceParticles& d, const DeviceNeighbours& nb,
                        uint32_t num_pieces, int threads, const PhysicsParams& phys,
                        cudaStream_t stream, int tpp = 1);

}  // namespace sph
