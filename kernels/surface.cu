// Surface particles (paper 4.1): mass-weighted centre of mass of the fluid neighbourhood and
// the fluid neighbour count, then compaction into sorted indices. Also the neighbour counts
// for NeighbourStats (same staging).
#include <cub/device/device_select.cuh>
#include <thrust/iterator/counting_iterator.h>

#include "cuda_check.cuh"
#include "neighbour_staging.cuh"
#include "pair_terms.cuh"
#include "surface.cuh"

namespace sph {

namespace {

constexpr uint32_t kNotFluidBit = 0x80000000u;  // tags staged indices of non-fluid particles

// Sums in the CPU backend's order and rounding (no contraction), so the criterion sees the
// same centre of mass offset bit for bit.
__global__ void surfaceKernel(const float4* __restrict__ pos, const float4* __restrict__ vel,
                              DeviceNeighbours nb, PhysicsParams P, SurfaceParams S,
                              uint8_t* __restrict__ flags) {
  extern __shared__ float4 smem[];
  float4* s_pos = smem;
  uint32_t* s_idx = reinterpret_cast<uint32_t*>(smem + blockDim.x);
  __shared__ StagedRanges r;
  const uint32_t piece = blockIdx.x;
  const uint32_t count = nb.piece_count[piece];
  const uint32_t i = nb.piece_start[piece] + threadIdx.x;
  const bool active = threadIdx.x < count;
  const bool fluid = active && kindOf(vel[i]) == kFluid;
  if (!__syncthreads_or(fluid)) {
    if (active) flags[i] = 0;
    return;
  }
  loadStagedRanges(nb, piece, r);
  float4 xi = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  if (active) xi = pos[i];
  float ox = 0.0f, oy = 0.0f, oz = 0.0f, msum = 0.0f;
  int neighbours = 0;
  forEachStaged(
      r,
      [&](int slot, uint32_t j) {
        s_pos[slot] = pos[j];
        s_idx[slot] = j | (baseKind(kindOf(vel[j])) == kFluid ? 0u : kNotFluidBit);
      },
      [&](int m) {
        if (!fluid) return;
        for (int s = 0; s < m; ++s) {
          const uint32_t j = s_idx[s];
          if (j & kNotFluidBit) continue;
          const float4 pj = s_pos[s];
          const float dx = __fsub_rn(pj.x, xi.x), dy = __fsub_rn(pj.y, xi.y),
                      dz = __fsub_rn(pj.z, xi.z);
          const float r2 = __fadd_rn(__fadd_rn(__fmul_rn(dx, dx), __fmul_rn(dy, dy)),
                                     __fmul_rn(dz, dz));
          if (r2 >= P.support2) continue;
          ox = __fadd_rn(ox, __fmul_rn(pj.w, dx));
          oy = __fadd_rn(oy, __fmul_rn(pj.w, dy));
          oz = __fadd_rn(oz, __fmul_rn(pj.w, dz));
          msum = __fadd_rn(msum, pj.w);
          neighbours += (j != i);
        }
      });
  if (active) flags[i] = fluid && isSurface(S, P.h, Vec3{ox, oy, oz}, msum, neighbours) ? 1 : 0;
}

__global__ void neighbourStatsKernel(const float4* __restrict__ pos,
                                     const float4* __restrict__ vel, DeviceNeighbours nb,
                                     PhysicsParams P, DeviceScalars* __restrict__ scalars) {
  extern __shared__ float4 smem[];
  float4* s_pos = smem;
  uint32_t* s_idx = reinterpret_cast<uint32_t*>(smem + blockDim.x);
  __shared__ StagedRanges r;
  __shared__ unsigned long long s_nsum, s_csum;
  const uint32_t piece = blockIdx.x;
  const uint32_t count = nb.piece_count[piece];
  const uint32_t i = nb.piece_start[piece] + threadIdx.x;
  const bool active = threadIdx.x < count;
  const bool fluid = active && kindOf(vel[i]) == kFluid;
  if (!__syncthreads_or(fluid)) return;
  if (threadIdx.x == 0) s_nsum = s_csum = 0ull;
  loadStagedRanges(nb, piece, r);
  float4 xi = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  if (active) xi = pos[i];
  uint32_t neighbours = 0;
  forEachStaged(
      r,
      [&](int slot, uint32_t j) {
        s_pos[slot] = pos[j];
        s_idx[slot] = j;
      },
      [&](int m) {
        if (!fluid) return;
        for (int s = 0; s < m; ++s) {
          const float4 pj = s_pos[s];
          const float r2 = distance2Rn(pj.x, pj.y, pj.z, xi.x, xi.y, xi.z);
          neighbours += (s_idx[s] != i && r2 < P.support2);
        }
      });
  if (fluid) {
    atomicAdd(&s_nsum, (unsigned long long)neighbours);
    atomicAdd(&s_csum, (unsigned long long)stagedTotal(r));
  }
  __syncthreads();
  if (threadIdx.x == 0) {
    atomicAdd(&scalars->neighbours, s_nsum);
    atomicAdd(&scalars->candidates, s_csum);
  }
}

}  // namespace

void launchSurfaceFlags(const DeviceParticles& d, const DeviceNeighbours& nb,
                        uint32_t num_pieces, int threads, const PhysicsParams& phys,
                        const SurfaceParams& surf, uint8_t* flags, cudaStream_t stream) {
  if (num_pieces == 0) return;
  const std::size_t smem = std::size_t(threads) * (sizeof(float4) + sizeof(uint32_t));
  surfaceKernel<<<num_pieces, threads, smem, stream>>>(d.pos, d.vel, nb, phys, surf, flags);
  CUDA_CHECK_LAUNCH();
}

std::size_t compactTempBytes(uint32_t n) {
  std::size_t bytes = 0;
  CUDA_CHECK(cub::DeviceSelect::Flagged(nullptr, bytes, thrust::counting_iterator<uint32_t>(0),
                                        (const uint8_t*)nullptr, (uint32_t*)nullptr,
                                        (int*)nullptr, (long long)n));
  return bytes;
}

void launchCompactFlagged(void* temp, std::size_t temp_bytes, const uint8_t* flags, uint32_t n,
                          uint32_t* out, int* d_count, cudaStream_t stream) {
  CUDA_CHECK(cub::DeviceSelect::Flagged(temp, temp_bytes, thrust::counting_iterator<uint32_t>(0),
                                        flags, out, d_count, (long long)n, stream));
}

void launchNeighbourStats(const DeviceParticles& d, const DeviceNeighbours& nb,
                          uint32_t num_pieces, int threads, const PhysicsParams& phys,
                          DeviceScalars* scalars, cudaStream_t stream) {
  if (num_pieces == 0) return;
  const std::size_t smem = std::size_t(threads) * (sizeof(float4) + sizeof(uint32_t));
  neighbourStatsKernel<<<num_pieces, threads, smem, stream>>>(d.pos, d.vel, nb, phys, scalars);
  CUDA_CHECK_LAUNCH();
}

}  // namespace sph
