// Surface particles (paper 4.1): mass-weighted centre of mass of the fluid neighbourhood and
// the fluid neighbour count, then compaction into sorted indices. Also the neighbour counts
// for NeighbourStats (same staging).
#include <cub/device/device_select.cuh>
#include <thrust/iterator/counting_iterator.h>

#include "cuda_check.cuh"
#include "pair_terms.cuh"
#include "surface.cuh"
#include "traversal.cuh"

namespace sph {

namespace {

constexpr uint32_t kNotFluidBit = 0x80000000u;  // tags staged indices of non-fluid particles

// One thread per particle (traversePiece with tpp = 1): the sums run in the CPU backend's order
// and rounding (no contraction), so the criterion sees the same centre of mass offset bit for
// bit.
struct SurfaceFlags : PairEvaluator {
  using Slots = StagedSlots<uint32_t>;  // j, tagged with kNotFluidBit
  const float4* __restrict__ positions;
  const float4* __restrict__ vel;
  const PhysicsParams& P;
  const SurfaceParams& S;
  uint8_t* __restrict__ flags;
  uint32_t* s_idx = Slots::array<0>();
  uint32_t i = 0;
  float ox = 0.0f, oy = 0.0f, oz = 0.0f, msum = 0.0f;
  int neighbours = 0;

  __device__ SurfaceFlags(const float4* pos, const float4* v, const PhysicsParams& p,
                          const SurfaceParams& s, uint8_t* f)
      : positions(pos), vel(v), P(p), S(s), flags(f) {}
  __device__ __forceinline__ bool isSelf(const PieceThread& t) const {
    return t.active && kindOf(vel[t.i]) == kFluid;
  }
  __device__ __forceinline__ void noSelf(const PieceThread& t) {
    if (t.active) flags[t.i] = 0;
  }
  __device__ __forceinline__ void loadSelf(const PieceThread& t, float4) { i = t.i; }
  __device__ __forceinline__ void stage(int slot, uint32_t j) {
    s_idx[slot] = j | (baseKind(kindOf(vel[j])) == kFluid ? 0u : kNotFluidBit);
  }
  __device__ __forceinline__ bool candidate(int s) const { return !(s_idx[s] & kNotFluidBit); }
  // The sums take x_j - x_i (as the CPU's), so r2 is formed from those: the same value as
  // p.r2(), whose differences only change sign, without 3 more subtractions per candidate.
  __device__ __forceinline__ void pair(const StagedPair& p) {
    const float4 pj = p.xj;
    const float dx = __fsub_rn(pj.x, p.xi.x), dy = __fsub_rn(pj.y, p.xi.y),
                dz = __fsub_rn(pj.z, p.xi.z);
    const float r2 =
        __fadd_rn(__fadd_rn(__fmul_rn(dx, dx), __fmul_rn(dy, dy)), __fmul_rn(dz, dz));
    if (r2 >= P.support2) return;
    ox = __fadd_rn(ox, __fmul_rn(pj.w, dx));
    oy = __fadd_rn(oy, __fmul_rn(pj.w, dy));
    oz = __fadd_rn(oz, __fmul_rn(pj.w, dz));
    msum = __fadd_rn(msum, pj.w);
    neighbours += (s_idx[p.s] != i);
  }
  __device__ __forceinline__ void reduce(int) {}
  __device__ __forceinline__ void finish(const PieceThread& t, bool fluid) {
    if (t.active)
      flags[t.i] = fluid && isSurface(S, P.h, Vec3{ox, oy, oz}, msum, neighbours) ? 1 : 0;
  }
};

__global__ void surfaceKernel(const float4* __restrict__ pos, const float4* __restrict__ vel,
                              DeviceNeighbours nb, PhysicsParams P, SurfaceParams S,
                              uint8_t* __restrict__ flags) {
  SurfaceFlags ev(pos, vel, P, S, flags);
  traversePiece(nb, ev, 1);
}

// Neighbours within R (self excluded), candidates (the 27 blocks' particles) and the candidates
// staged after the piece's filter, one thread per particle.
struct NeighbourStats : PairEvaluator {
  using Slots = StagedSlots<uint32_t>;  // j
  static constexpr bool kCountStaged = true;
  const float4* __restrict__ positions;
  const float4* __restrict__ vel;
  const PhysicsParams& P;
  DeviceScalars* __restrict__ scalars;
  unsigned long long* s_sum;  // the block's neighbours, candidates and staged (shared)
  uint32_t* s_idx = Slots::array<0>();
  uint32_t i = 0;
  uint32_t neighbours = 0;

  __device__ NeighbourStats(const float4* pos, const float4* v, const PhysicsParams& p,
                            DeviceScalars* sc, unsigned long long* sum)
      : positions(pos), vel(v), P(p), scalars(sc), s_sum(sum) {}
  __device__ __forceinline__ bool isSelf(const PieceThread& t) const {
    return t.active && kindOf(vel[t.i]) == kFluid;
  }
  __device__ __forceinline__ void begin() {
    if (threadIdx.x == 0) s_sum[0] = s_sum[1] = s_sum[2] = 0ull;
  }
  __device__ __forceinline__ void loadSelf(const PieceThread& t, float4) { i = t.i; }
  __device__ __forceinline__ void stage(int slot, uint32_t j) { s_idx[slot] = j; }
  __device__ __forceinline__ void pair(const StagedPair& p) {
    neighbours += (s_idx[p.s] != i && p.r2() < P.support2);
  }
  __device__ __forceinline__ void reduce(int) {}
  __device__ __forceinline__ void finish(const PieceThread& t, bool fluid) {
    if (fluid) {
      atomicAdd(&s_sum[0], (unsigned long long)neighbours);
      atomicAdd(&s_sum[1], (unsigned long long)stagedTotal(*t.ranges));
      atomicAdd(&s_sum[2], (unsigned long long)t.ranges->staged);
    }
    __syncthreads();
    if (threadIdx.x == 0) {
      atomicAdd(&scalars->neighbours, s_sum[0]);
      atomicAdd(&scalars->candidates, s_sum[1]);
      atomicAdd(&scalars->staged, s_sum[2]);
    }
  }
};

__global__ void neighbourStatsKernel(const float4* __restrict__ pos,
                                     const float4* __restrict__ vel, DeviceNeighbours nb,
                                     PhysicsParams P, DeviceScalars* __restrict__ scalars) {
  __shared__ unsigned long long s_sum[3];
  NeighbourStats ev(pos, vel, P, scalars, s_sum);
  traversePiece(nb, ev, 1);
}

}  // namespace

void launchSurfaceFlags(const DeviceParticles& d, const DeviceNeighbours& nb,
                        uint32_t num_pieces, int threads, const PhysicsParams& phys,
                        const SurfaceParams& surf, uint8_t* flags, cudaStream_t stream) {
  if (num_pieces == 0) return;
  const std::size_t smem = stagedBytes<SurfaceFlags>(threads);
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
  const std::size_t smem = stagedBytes<NeighbourStats>(threads);
  neighbourStatsKernel<<<num_pieces, threads, smem, stream>>>(d.pos, d.vel, nb, phys, scalars);
  CUDA_CHECK_LAUNCH();
}

}  // namespace sph
