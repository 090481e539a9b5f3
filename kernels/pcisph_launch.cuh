// Launchers of the PCISPH stages (Solenthaler & Pajarola 2009; math in pcisph.cuh): the force
// passes without and with pressure, the prediction and the predicted density with the pressure
// correction. One CUDA block of N x tpp threads per piece of B', as density.cu and forces.cu.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

#include "blocks.cuh"
#include "forces.cuh"
#include "params.cuh"
#include "pcisph.cuh"
#include "sort_keys.cuh"

namespace sph {

// acc[i] = anp[i] = gravity + viscosity for fluid (0 for walls); raises scalars->vmax2/amax2.
void launchNonPressureForces(const DeviceParticles& d, float4* acc, float4* anp,
                             const DeviceNeighbours& nb, uint32_t num_pieces, int threads,
                             const PhysicsParams& phys, DeviceScalars* scalars,
                             cudaStream_t stream, int tpp);

// acc[i] = anp[i] + pressure acceleration (rest density, rhop's p, positions pos).
void launchPressureForces(const DeviceParticles& d, float4* acc, const float4* anp,
                          const DeviceNeighbours& nb, uint32_t num_pieces, int threads,
                          const PhysicsParams& phys, DeviceScalars* scalars, cudaStream_t stream,
                          int tpp);

// xstar[i] = (x*, mass): the prediction for fluid, the position for walls.
void launchPredict(const DeviceParticles& d, const float4* acc, float4* xstar, uint32_t n,
                   float dt, const PhysicsParams& phys, cudaStream_t stream);

// rhop[i] = (rho*, pcisphPressure) for fluid from xstar; raises scalars->rho_err.
void launchPredictedDensity(const DeviceParticles& d, const float4* xstar,
                            const DeviceNeighbours& nb, uint32_t num_pieces, int threads,
                            const PhysicsParams& phys, const PcisphParams& q,
                            DeviceScalars* scalars, cudaStream_t stream, int tpp);

}  // namespace sph
