// The one traversal of a piece of B' that every per-pair pass runs (density, continuity, wall
// pressure, forces, PCISPH, surface, neighbour statistics): one CUDA block per piece, tpp
// threads per particle, the 27 neighbour blocks staged through shared memory in rounds
// (neighbour_staging.cuh). A pass is an evaluator, after HOOMD-blue's pair evaluators: it holds
// its kernel's arguments and its per-thread sums and says what a pair adds; traversePiece owns
// everything else, so a change of the traversal (piece size, staging, masks, warp per piece) is
// made here once. The evaluator is built in its kernel and inlined, so it costs nothing over a
// hand-written kernel (against the kernels it replaced: the same floating-point instructions in
// the same order in the PTX, no more registers, no spills).
//
// The evaluator interface, in the order traversePiece uses it:
//   using Slots = StagedSlots<T...>   the per-slot shared arrays staged beside the position
//                                     (the launch's shared bytes: stagedBytes<Eval>(threads))
//   kMaskPass                         walk the slots with forEachInRange, else one by one
//                                     (the mask pays for a dear pair term only: see there)
//   kPairs                            false: no neighbour walk at all
//   kCountStaged                      StagedRanges::staged counts the staged candidates
//   positions                         (x, y, z, m) of the self particles and the neighbours
//   bool isSelf(t)                    whether t.i is a "self" particle of the pass (fluid, wall)
//   void noSelf(t)                    the piece holds none: what is written then, before return
//   void begin()                      before the barrier of loadStagedRanges (thread 0 resets
//                                     the block's shared sums that finish reads)
//   void loadSelf(t, x)               the self state; x = positions[t.i] (0 where !t.active)
//   void stage(slot, j)               stages neighbour j into slot (its position is staged)
//   bool candidate(s)                 a slot filter before any distance (fluid neighbours only)
//   void pair(const StagedPair& p)    what the pair of i with the neighbour in slot p.s adds
//                                     (the support test included, see StagedPair)
//   float support2()                  kMaskPass only: the radius^2 of the mask
//   void reduce(tpp)                  groupSum of the lane sums (all lanes call it)
//   void finish(t, self)              the writes; every thread calls it (may __syncthreads)
// PairEvaluator gives the defaults of kMaskPass, kPairs, kCountStaged, noSelf, begin and
// candidate. The hooks are __forceinline__: pass and traversal then compile as one function
// whatever the inliner thinks of a long pair term, as the hand-written kernels did (the same FMA
// contractions).
#pragma once

#if !defined(__CUDACC__)
#error "traversal.cuh is device code; include it only from .cu files"
#endif

#include <cstddef>
#include <tuple>

#include "blocks.cuh"
#include "common.cuh"
#include "neighbour_staging.cuh"

namespace sph {

// The dynamic shared memory of a pair pass: blockDim.x staged positions (x, y, z, m), then the
// evaluator's per-slot arrays.
__device__ __forceinline__ float4* stagedMemory() {
  extern __shared__ float4 staged_memory[];
  return staged_memory;
}

// The per-slot arrays an evaluator stages beside the position, in this order, each blockDim.x
// long. Sizes must not grow along the list, so that every array is aligned for any blockDim.x.
template <class... T>
struct StagedSlots {
  static constexpr std::size_t kBytes = (sizeof(float4) + ... + sizeof(T));  // per slot

  // Where array `index` starts, in bytes per slot (times blockDim.x): the positions and the
  // arrays before it.
  __host__ __device__ static constexpr std::size_t offset(int index) {
    constexpr std::size_t sizes[] = {sizeof(float4), sizeof(T)...};
    std::size_t o = 0;
    for (int a = 0; a <= index; ++a) o += sizes[a];
    return o;
  }
  __host__ __device__ static constexpr bool nonIncreasing() {
    constexpr std::size_t sizes[] = {sizeof(float4), sizeof(T)...};
    for (std::size_t a = 1; a < sizeof...(T) + 1; ++a)
      if (sizes[a] > sizes[a - 1]) return false;
    return true;
  }
  static_assert(nonIncreasing(), "StagedSlots: list the larger types first (alignment)");

  template <int I>
  using Type = std::tuple_element_t<I, std::tuple<T...>>;

  template <int I>
  __device__ __forceinline__ static Type<I>* array() {
    return reinterpret_cast<Type<I>*>(reinterpret_cast<char*>(stagedMemory()) +
                                      blockDim.x * offset(I));
  }
};

// Shared bytes for a launch of `threads` threads: one slot per thread.
template <class Eval>
constexpr std::size_t stagedBytes(int threads) {
  return std::size_t(threads) * Eval::Slots::kBytes;
}

// What traversePiece tells the evaluator about the calling thread.
struct PieceThread {
  uint32_t i;                  // its particle (sorted index; valid only if active)
  int sub;                     // its lane among the tpp that share the particle
  bool active;                 // the piece has a particle for it
  const StagedRanges* ranges;  // the piece's neighbour ranges (loaded after begin)
};

// The neighbour in slot s of self particle i, as a pair term sees it: xj = (x, y, z, m) of j,
// r() = x_i - x_j and r2() = |r|^2 in the CPU backend's rounding (no contraction, distance2Rn),
// so that each "within the support" decision is bitwise the CPU's. The support test itself is
// the evaluator's, as the CPU backend writes it per pass (NaN distances: `!(r2 < R^2)` skips
// them, `r2 >= R^2` does not; PCISPH's pair term tests its own r2). r and r2 are computed where
// the pair term asks for them: computed up front, the shift term's differences would live
// across the acceleration (2-5 more registers in the force pass).
struct StagedPair {
  int s;
  float4 xi, xj;
  __device__ __forceinline__ Vec3 r() const {
    return Vec3{__fsub_rn(xi.x, xj.x), __fsub_rn(xi.y, xj.y), __fsub_rn(xi.z, xj.z)};
  }
  __device__ __forceinline__ float r2() const {
    return distance2Rn(xi.x, xi.y, xi.z, xj.x, xj.y, xj.z);
  }
};

// Defaults of the evaluator interface; an evaluator hides what it needs otherwise.
struct PairEvaluator {
  static constexpr bool kMaskPass = false;
  static constexpr bool kPairs = true;
  static constexpr bool kCountStaged = false;
  __device__ __forceinline__ void noSelf(const PieceThread&) {}
  __device__ __forceinline__ void begin() {}
  __device__ __forceinline__ bool candidate(int) const { return true; }
};

// Runs the pass `ev` over piece blockIdx.x; every thread of the block must call it.
template <class Eval>
__device__ __forceinline__ void traversePiece(const DeviceNeighbours& nb, Eval& ev, int tpp) {
  __shared__ StagedRanges r;
  const uint32_t piece = blockIdx.x;
  const uint32_t count = nb.piece_count[piece];
  // tpp threads per particle: lane `sub` walks the staged slots sub, sub + tpp, ...
  const uint32_t slot_i = threadIdx.x / tpp;
  const PieceThread t{nb.piece_start[piece] + slot_i, int(threadIdx.x % tpp), slot_i < count,
                      &r};
  const bool self = ev.isSelf(t);
  if (!__syncthreads_or(self)) {
    ev.noSelf(t);
    return;
  }
  ev.begin();
  loadStagedRanges(nb, piece, r);  // (synchronises: begin's resets are seen by every thread)
  float4 xi = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  if (t.active) xi = ev.positions[t.i];
  ev.loadSelf(t, xi);
  if constexpr (Eval::kPairs) {
    // Only the candidates within R of the self particles' box are staged, each in its lane's
    // class (neighbour_staging.cuh: the sums are bitwise those of staging all 27 blocks, in
    // fewer slots). Every pass's pair terms take r^2 < P.support2 at most.
    __shared__ PieceBox box;
    __shared__ float box_scratch[6 * 32];
    buildPieceBox(self, xi, nb.prune != 0, ev.P.support2, box, box_scratch);
    float4* s_pos = stagedMemory();
    const auto visit = [&](int s) {
      if (ev.candidate(s)) ev.pair(StagedPair{s, xi, s_pos[s]});
    };
    forEachStaged<Eval::kCountStaged>(
        r, tpp, [&](uint32_t j) { return box.reaches(ev.positions[j]); },
        [&](int slot, uint32_t j) {
          s_pos[slot] = ev.positions[j];  // read again: kept across the ballot, it costs 8-16
          ev.stage(slot, j);              // registers in the pair walk
        },
        [&](int m) {  // m: this lane's slot bound
          if (!self) return;
          // Ascending slots per lane either way, so each lane's sums run in the CPU's order.
          if constexpr (Eval::kMaskPass)
            forEachInRange(s_pos, m, t.sub, tpp, xi.x, xi.y, xi.z, ev.support2(), visit);
          else
            for (int s = t.sub; s < m; s += tpp) visit(s);
        });
  }
  ev.reduce(tpp);
  ev.finish(t, self);
}

}  // namespace sph
