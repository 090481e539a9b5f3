// Device-only helpers shared by the per-piece kernels (density, forces, surface): one CUDA
// block per piece of B', one thread per particle of the piece (paper 3.2-3.3, Figure 4).
// The 27 neighbour blocks (neighbourRange order) are read as one concatenation of particle
// ranges; ranges that touch in memory are merged, which keeps the order t = 0..26 / sorted j
// but saves partial rounds. Each round every thread takes one candidate, those within reach of
// the piece are packed into shared memory in order, __syncthreads, then every thread walks the
// staged particles in order, so each thread's sums run in exactly the CPU backend's order.
// traversal.cuh puts these together into the one traversal that every pair pass runs.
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
  uint32_t staged;     // candidates kept by forEachStaged's filter so far (thread 0 counts)
  uint32_t warp_kept[32];  // the current round's per-warp ballots of kept (blockDim.x > 32)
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
    r.staged = 0;
  }
  __syncthreads();
}

__device__ __forceinline__ uint32_t stagedTotal(const StagedRanges& r) { return r.off[r.count]; }

// Rounds of blockDim.x candidates (the 27 blocks' particles in order): keep(j) says whether
// candidate j is staged, load(slot, j) stages it (one thread per slot), then use(m) lets every
// thread walk its lane's slots sub, sub + tpp, ... < m. Without a filter the candidate of round
// index v sits in slot v, as it always did, so lane sub sums the candidates v = sub (mod tpp)
// in order. The filter must not move a candidate to another lane (each lane's partial sum would
// round differently), so the kept candidates are packed within their lane's class: the k-th
// kept candidate of class c goes to slot tpp k + c, and each lane's m covers its own class. Each
// lane then sums, in order, exactly what it summed before less the dropped candidates, so a
// filter that drops only particles no pair term takes leaves every sum bitwise what it was. The
// slots of a class with fewer kept candidates than another are left unwritten and never read.
// blockDim.x is a multiple of tpp (a power of two <= 32). kCount: r.staged counts the kept
// candidates (the neighbour statistics; it costs registers elsewhere). Every thread of the block
// must call it (it contains __syncthreads).
template <bool kCount, class Keep, class Load, class Use>
__device__ __forceinline__ void forEachStaged(StagedRanges& r, int tpp, Keep&& keep, Load&& load,
                                              Use&& use) {
  const uint32_t total = stagedTotal(r);
  const int lane = int(threadIdx.x & 31u), warp = int(threadIdx.x >> 5);
  const int warps = int((blockDim.x + 31u) >> 5);
  const int cls = lane % tpp;  // = threadIdx.x % tpp: the lane class of this thread's candidates
  uint32_t class_mask = 0u;    // the lanes of a warp in this class
  for (int l = cls; l < 32; l += tpp) class_mask |= 1u << l;
  const uint32_t below = class_mask & ((1u << lane) - 1u);
  int cur = 0;  // this thread's range cursor: its virtual index only grows
  for (uint32_t base = 0; base < total; base += blockDim.x) {
    const uint32_t v = base + threadIdx.x;
    uint32_t j = 0;
    bool k = false;
    if (v < total) {
      while (v >= r.off[cur + 1]) ++cur;
      j = r.begin[cur] + (v - r.off[cur]);
      k = keep(j);
    }
    const uint32_t ballot = __ballot_sync(__activemask(), k);
    int rank = __popc(ballot & below), kept = __popc(ballot & class_mask);
    if (warps > 1) {  // the same class in the warps before this one, and the class's total
      if (lane == 0) r.warp_kept[warp] = ballot;
      __syncthreads();
      rank = 0;
      kept = 0;
      for (int w = 0; w < warps; ++w) {
        const int n = __popc(r.warp_kept[w] & class_mask);
        if (w < warp) rank += n;
        kept += n;
      }
      rank += __popc(ballot & below);
    }
    if (k) load(tpp * rank + cls, j);
    if (kCount && threadIdx.x == 0) {  // the round's kept candidates
      uint32_t all = 0;
      for (int w = 0; w < warps; ++w) all += __popc(warps > 1 ? r.warp_kept[w] : ballot);
      r.staged += all;
    }
    __syncthreads();
    use(tpp * kept);
    __syncthreads();
  }
}

// The box of the particles whose sums a pass computes (its "self" particles of a piece), and
// the filter of forEachStaged: a candidate farther than R from the box cannot be within R of
// any of them. The test has a relative margin of 1e-5 on R^2 over the pair terms' rounded
// distance (distance2Rn errs by a few ulp), so no pair a pass would take is dropped. A NaN
// candidate is kept (its pairs fail the support tests as before); a non-finite self position
// (a NaN run, caught by the guards) turns the filter off for its piece, as does prune == 0.
struct PieceBox {
  float lo[3], hi[3];
  float reach2;  // R^2 with the margin; +inf: keep everything

  __device__ __forceinline__ bool reaches(float4 p) const {
    const float dx = fmaxf(fmaxf(lo[0] - p.x, p.x - hi[0]), 0.0f);
    const float dy = fmaxf(fmaxf(lo[1] - p.y, p.y - hi[1]), 0.0f);
    const float dz = fmaxf(fmaxf(lo[2] - p.z, p.z - hi[2]), 0.0f);
    return !(dx * dx + dy * dy + dz * dz > reach2);
  }
};

// Every thread calls it (it synchronises); `in` says whether x is one of the box's particles.
// box is in shared memory; scratch holds 6 floats per warp.
__device__ __forceinline__ void buildPieceBox(bool in, float4 x, bool prune, float support2,
                                              PieceBox& box, float* scratch) {
  const bool finite = !in || (isfinite(x.x) && isfinite(x.y) && isfinite(x.z));
  const bool off = !prune || __syncthreads_or(!finite);
  float v[6] = {in ? x.x : INFINITY,  in ? x.y : INFINITY,  in ? x.z : INFINITY,
                in ? -x.x : INFINITY, in ? -x.y : INFINITY, in ? -x.z : INFINITY};
  const unsigned mask = __activemask();
  for (int o = 16; o > 0; o >>= 1)
    for (int a = 0; a < 6; ++a) v[a] = fminf(v[a], __shfl_xor_sync(mask, v[a], o));
  const int lane = int(threadIdx.x & 31u), warp = int(threadIdx.x >> 5);
  const int warps = int((blockDim.x + 31u) >> 5);
  if (lane == 0)
    for (int a = 0; a < 6; ++a) scratch[6 * warp + a] = v[a];
  __syncthreads();
  if (threadIdx.x == 0) {
    for (int w = 1; w < warps; ++w)
      for (int a = 0; a < 6; ++a) v[a] = fminf(v[a], scratch[6 * w + a]);
    for (int a = 0; a < 3; ++a) {
      box.lo[a] = off ? -INFINITY : v[a];
      box.hi[a] = off ? INFINITY : -v[a + 3];
    }
    box.reach2 = off ? INFINITY : support2 * (1.0f + 1.0e-5f);
  }
  __syncthreads();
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
