// Per-particle decisions of the distributed step (src/dist/domain.h), written once for the CPU
// backend and the CUDA kernels (kernels/distribution.cu): the owner rank of a sort key, the ranks
// whose key range meets one of the 27 blocks around a block, and whether a block touches one of
// a sorted list of blocks. Sort keys are (Morton key << 32) | id; rank r owns
// [split[r], split[r + 1]) with split[0] = 0 and split[P] = 2^62 (dist/decomposition.h).
#pragma once

#include "common.cuh"
#include "morton.cuh"

namespace sph {

SPH_HD uint64_t sortKeyHD(uint32_t key, uint32_t id) {
  return ((uint64_t)key << 32) | (uint64_t)id;
}

// The merge of two runs sorted by (key, id), written as a rank computation so that every element
// finds its place on its own (one thread each, no merge path): the element j of one run lands at
// j + (the number of elements of the other run below it). Sort keys are distinct (ids are
// unique), so no two elements compare equal and the result is the order a sort of both runs
// together gives. Element j of a run is sortKeyHD(keys[j], ids[perm ? perm[j] : j]).
SPH_HD uint32_t countBelow(const uint32_t* keys, const uint32_t* ids, const uint32_t* perm,
                           uint32_t n, uint64_t k) {
  uint32_t lo = 0, hi = n;  // first element >= k
  while (lo < hi) {
    const uint32_t mid = (lo + hi) >> 1;
    if (sortKeyHD(keys[mid], ids[perm ? perm[mid] : mid]) < k) lo = mid + 1;
    else hi = mid;
  }
  return lo;
}

// Last rank whose range begins at or before k (empty ranges repeat a splitter; the last of them
// owns it): upper_bound over split[1 .. P-1].
SPH_HD int ownerOfSortKey(const uint64_t* split, int num_ranks, uint64_t k) {
  int lo = 1, hi = num_ranks;  // search [1, P) for the first splitter > k
  while (lo < hi) {
    const int mid = (lo + hi) >> 1;
    if (split[mid] <= k) lo = mid + 1;
    else hi = mid;
  }
  return lo - 1;
}

// The sort keys [*a, *b) of the particles in the t-th (0..26, neighbourRange's order) block
// around block_key; false when that block is off the grid.
SPH_HD bool neighbourSortKeys(uint32_t block_key, int block_shift, int t, uint64_t* a,
                              uint64_t* b) {
  const uint32_t nk =
      neighbourBlockKey(block_key, block_shift, t % 3 - 1, (t / 3) % 3 - 1, t / 9 - 1);
  if (nk == 0xFFFFFFFFu) return false;
  const int bits = 3 * block_shift;
  *a = (uint64_t)nk << bits << 32;
  *b = ((uint64_t)nk + 1) << bits << 32;
  return true;
}

// The ranks other than `me` with a non-empty key range meeting one of the 27 blocks around
// block_key (itself included): *lo and *hi receive the lowest and highest of them; returns false
// when there is none (the block is interior to this rank).
SPH_HD bool neighbourRankSpan(const uint64_t* split, int num_ranks, uint32_t block_key,
                              int block_shift, int me, int* lo, int* hi) {
  bool any = false;
  int l = num_ranks, h = -1;
  uint64_t a = 0, b = 0;
  for (int t = 0; t < 27; ++t) {
    if (!neighbourSortKeys(block_key, block_shift, t, &a, &b)) continue;
    const int first = ownerOfSortKey(split, num_ranks, a);
    const int last = ownerOfSortKey(split, num_ranks, b - 1);
    for (int r = first; r <= last; ++r) {
      if (r == me || split[r] >= split[r + 1]) continue;
      any = true;
      l = r < l ? r : l;
      h = r > h ? r : h;
    }
  }
  *lo = l;
  *hi = h;
  return any;
}

// True when rank r's (non-empty) key range meets one of the 27 blocks around block_key.
SPH_HD bool blockFacesRank(const uint64_t* split, int num_ranks, uint32_t block_key,
                           int block_shift, int r) {
  if (split[r] >= split[r + 1]) return false;
  uint64_t a = 0, b = 0;
  for (int t = 0; t < 27; ++t)
    if (neighbourSortKeys(block_key, block_shift, t, &a, &b) && a < split[r + 1] && split[r] < b)
      return true;
  return false;
}

// True when one of the 27 blocks around block_key is in the sorted list `blocks` (n entries).
// A rank's particle is a ghost of rank q exactly when its block touches a block that q occupies
// (the neighbour search of q's particles visits it).
SPH_HD bool blockTouchesAny(const uint32_t* blocks, int n, uint32_t block_key, int block_shift) {
  for (int t = 0; t < 27; ++t) {
    const uint32_t nk = neighbourBlockKey(block_key, block_shift, t % 3 - 1, (t / 3) % 3 - 1,
                                          t / 9 - 1);
    if (nk != 0xFFFFFFFFu && findBlock(blocks, n, nk) >= 0) return true;
  }
  return false;
}

// The piece (paper B') holding sorted index i: the last piece whose first index is <= i
// (piece_start ascending, num_pieces > 0, i inside the pieces). Marks the pieces a split pass
// runs first (backend.h, Pieces::kExporting).
SPH_HD uint32_t pieceOfIndex(const uint32_t* piece_start, uint32_t num_pieces, uint32_t i) {
  uint32_t lo = 0, hi = num_pieces;  // piece_start[lo] <= i < piece_start[hi]
  while (hi - lo > 1) {
    const uint32_t mid = lo + (hi - lo) / 2;
    if (piece_start[mid] <= i) lo = mid;
    else hi = mid;
  }
  return lo;
}

}  // namespace sph
