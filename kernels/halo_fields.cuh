// Gather/scatter of one rho/p component at a list of sorted indices, for the MPI halo refresh:
// only the exported/imported values cross PCIe (through pinned staging), not the whole array.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

namespace sph {

// out[k] = component c (0: rho, 1: p) of rhop[idx[k]], k < n.
void launchGatherRhoP(const float2* rhop, int c, const uint32_t* idx, uint32_t n, float* out,
                      cudaStream_t stream);
// component c of rhop[idx[k]] = in[k], k < n (indices distinct).
void launchScatterRhoP(float2* rhop, int c, const uint32_t* idx, uint32_t n, const float* in,
                       cudaStream_t stream);

}  // namespace sph
