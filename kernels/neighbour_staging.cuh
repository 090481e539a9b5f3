// Device-only helpers shared by the per-piece kernels (density, forces, surface): one CUDA
// block per piece of B', one thread per particle of the piece (paper 3.2-3.3, Figure 4).
// The 27 neighbour blocks (neighbourRange order) are read as one concatenation of particle
// ranges; ranges that touch in memory are merged, which keeps the order t = 0..26 / sorted j
// but saves partial rounds. Each round every thread stages one particle into shared memory,
// __syncthreads, then every thread walks the staged particles in order, so each thread's sums
// run in exactly the CPU backend's order. traversal.cuh puts these together into the one
// traversal that every pair pass runs.
#pragma once

#if !defined(__CUDACC__)
#error "neighbour_staging.cuh is device code; include it only from .cu files"
#endif

#include "blocks.cuh"
#include "common.cuh"
#include "morton.cuh"

namespace sph {

struct StagedRanges {
  uint32_t begin[27];  // first particle of merged range c
  uint32_t off[28];    // prefix of range lengths: range c holds virtual [off[c], off[c+1])
  int count;           // merged ranges
  uint32_t tb[27], te[27];  // raw neighbourRange output
};

__device__ __forceinline__ uint32_t kindOf(float4 vel) { return __float_as_uint(vel.w); }

// Fills r (in shared memory) for `piece`; all threads of the block must call it.
__device__ __forceinline__ void loadStagedRanges(const DeviceNeighbours& nb, uint32_t piece,
                                                 StagedRanges& r) {
  const uint32_t bk = nb.block_keys[nb.piece_block[piece]];
  for (int t = threadIdx.x; t < 27; t += blockDim.x)
    neighbourRange(nb.block_keys, nb.block_start, nb.num_blocks, bk, nb.block_shift, t, r.tb[t],
                   r.te[t]);
  __syncthreads();
  if (threadIdx.x == 0) {
    int c = 0;
    uint32_t total = 0, last_end = 0xFFFFFFFFu;
    for (int t = 0; t < 27; ++t) {
      const uint32_t b = r.tb[t], e = r.te[t];
      if (e == b) continue;
      if (!(c > 0 && b == last_end)) {  // not contiguous with the previous range: new range
        r.begin[c] = b;
        r.off[c] = total;
        ++c;
      }
      total += e - b;
      last_end = e;
    }
    r.off[c] = total;
    r.count = c;
  }
  __syncthreads();
}

__device__ __forceinline__ uint32_t stagedTotal(const StagedRanges& r) { return r.off[r.count]; }

// Rounds of blockDim.x staged particles: load(slot, j) stages particle j into slot `slot`
// (called by at most one thread per slot), then use(m) lets every thread read slots 0..m-1.
// Every thread of the block must call it (it contains __syncthreads).
template <class Load, class Use>
__device__ __forceinline__ void forEachStaged(const StagedRanges& r, Load&& load, Use&& use) {
  const uint32_t total = stagedTotal(r);
  int cur = 0;  // this thread's range cursor: its virtual index only grows
  for (uint32_t base = 0; base < total; base += blockDim.x) {
    const uint32_t v = base + threadIdx.x;
    if (v < total) {
      while (v >= r.off[cur + 1]) ++cur;
      load(int(threadIdx.x), r.begin[cur] + (v - r.off[cur]));
    }
    __syncthreads();
    use(int(min(uint32_t(blockDim.x), total - base)));
    __syncthreads();
  }
}

// Squared distance with the CPU backend's rounding (no FMA contraction), so that the
// "within R" decision is bitwise the same on both backends.
__device__ __forceinline__ float distance2Rn(float ax, float ay, float az, float bx, float by,
                                             float bz) {
  const float dx = __fsub_rn(ax, bx), dy = __fsub_rn(ay, by), dz = __fsub_rn(az, bz);
  return __fadd_rn(__fadd_rn(__fmul_rn(dx, dx), __fmul_rn(dy, dy)), __fmul_rn(dz, dz));
}

// Calls body(s) for this thread's staged slots s = sub, sub + tpp, ... < m that lie within the
// support radius of (x, y, z), in ascending order. A first pass over the slots only tests
// distances and collects a 32-bit mask per chunk of 32 slots; the second pass runs the pair term
// over the set bits. Without it a warp pays for the full pair term on nearly every candidate,
// since some lane almost always has that candidate in range (only ~15% of the candidates in 27
// blocks are neighbours). Used by the force pass only: measured on an H100 (255,600 fluid
// particles, N = 16, 2 threads per particle) it took the force pass from 0.492 to 0.447 ms but
// the cheap density pass from 0.451 to 0.523 ms, whose pair term costs less than the mask.
template <class Body>
__device__ __forceinline__ void forEachInRange(const float4* s_pos, int m, int sub, int tpp,
                                               float x, float y, float z, float support2,
                                               Body&& body) {
  for (int c = 0; c < m; c += 32) {
    const int end = min(m, c + 32);
    uint32_t mask = 0u;
    for (int s = c + sub; s < end; s += tpp) {
      const float4 pj = s_pos[s];
      if (distance2Rn(x, y, z, pj.x, pj.y, pj.z) < support2) mask |= 1u << (s - c);
    }
    while (mask) {
      const int s = c + __ffs(mask) - 1;
      mask &= mask - 1u;
      body(s);
    }
  }
}

// Sum over the tpp consecutive lanes that share one particle (tpp a power of two <= 32): an
// xor butterfly, so every lane ends with the same, deterministic value. All lanes of the warp
// must call it (converged; a partial last warp is fine since groups never straddle warps).
__device__ __forceinline__ float groupSum(float v, int tpp) {
  const unsigned mask = __activemask();
  for (int o = tpp >> 1; o > 0; o >>= 1) v += __shfl_xor_sync(mask, v, o);
  return v;
}

}  // namespace sph
