#include "halo_fields.cuh"

namespace sph {
namespace {

__global__ void gatherRhoPKernel(const float2* __restrict__ rhop, int c,
                                 const uint32_t* __restrict__ idx, uint32_t n,
                                 float* __restrict__ out) {
  const uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= n) return;
  const float2 v = rhop[idx[k]];
  out[k] = c == 0 ? v.x : v.y;
}

__global__ void scatterRhoPKernel(float2* __restrict__ rhop, int c,
                                  const uint32_t* __restrict__ idx, uint32_t n,
                                  const float* __restrict__ in) {
  const uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= n) return;
  if (c == 0)
    rhop[idx[k]].x = in[k];
  else
    rhop[idx[k]].y = in[k];
}

}  // namespace

void launchGatherRhoP(const float2* rhop, int c, const uint32_t* idx, uint32_t n, float* out,
                      cudaStream_t stream) {
  if (n == 0) return;
  gatherRhoPKernel<<<(n + 255) / 256, 256, 0, stream>>>(rhop, c, idx, n, out);
}

void launchScatterRhoP(float2* rhop, int c, const uint32_t* idx, uint32_t n, const float* in,
                       cudaStream_t stream) {
  if (n == 0) return;
  scatterRhoPKernel<<<(n + 255) / 256, 256, 0, stream>>>(rhop, c, idx, n, in);
}

}  // namespace sph
