// The per-particle decisions of the distributed step (kernels/halo_select.cuh) against
// brute-force definitions: the owner of a sort key, the ranks a block's neighbourhood meets, and
// whether a block touches a list of blocks, and the merge of sorted owned particles with sorted
// ghosts. Both backends' stages are built on these.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>
#include <vector>

#include "backend/cpu/cpu_neighbours.h"
#include "halo_select.cuh"

namespace {

using namespace sph;

constexpr uint64_t kEnd = uint64_t(1) << 62;

// Rank r owns [split[r], split[r + 1]); with empty ranges (equal splitters) the last of them owns
// the key: the last rank whose range begins at or before it.
int bruteOwner(const std::vector<uint64_t>& split, uint64_t k) {
  int owner = 0;
  for (int r = 0; r + 1 < int(split.size()); ++r)
    if (split[r] <= k) owner = r;
  return owner;
}

std::vector<uint64_t> randomSplit(std::mt19937& rng, int ranks, int block_shift, bool empties) {
  const uint64_t keys = uint64_t(1) << 30;  // particle keys below 2^30
  std::uniform_int_distribution<uint64_t> u(0, keys - 1);
  std::vector<uint64_t> s(ranks + 1);
  s[0] = 0;
  s[ranks] = kEnd;
  for (int r = 1; r < ranks; ++r) s[r] = (u(rng) << 32) | (u(rng) & 0xFFFF);
  std::sort(s.begin() + 1, s.end() - 1);
  if (empties && ranks > 3) s[2] = s[1];  // an empty range
  (void)block_shift;
  return s;
}

TEST(HaloSelect, OwnerIsTheRangeHoldingTheKey) {
  std::mt19937 rng(3);
  for (int ranks : {1, 2, 3, 5, 8}) {
    for (bool empties : {false, true}) {
      const auto split = randomSplit(rng, ranks, 3, empties);
      std::uniform_int_distribution<uint64_t> u(0, (uint64_t(1) << 62) - 1);
      for (int t = 0; t < 2000; ++t) {
        uint64_t k = u(rng);
        if (t % 7 == 0) k = split[std::size_t(t) % split.size()] - (t % 2);  // at the edges
        if (k >= kEnd) k = kEnd - 1;
        const int r = ownerOfSortKey(split.data(), ranks, k);
        ASSERT_EQ(r, bruteOwner(split, k)) << "ranks " << ranks << " key " << k;
        ASSERT_LE(split[r], k);
        ASSERT_TRUE(k < split[r + 1] || r == ranks - 1);
      }
    }
  }
}

TEST(HaloSelect, RankSpanAndFacingAgreeWithBruteForce) {
  std::mt19937 rng(11);
  const int shift = 3;
  const uint32_t nb = kGridCells >> shift;  // blocks per axis
  std::uniform_int_distribution<uint32_t> ub(0, nb - 1);
  for (int ranks : {2, 3, 6}) {
    const auto split = randomSplit(rng, ranks, shift, true);
    for (int t = 0; t < 300; ++t) {
      const uint32_t bx = t % 10 == 0 ? 0 : ub(rng), by = ub(rng), bz = t % 9 == 0 ? nb - 1 : ub(rng);
      const uint32_t bk = mortonEncode(bx, by, bz);
      const int me = int(rng() % uint32_t(ranks));
      // Brute force: every particle key of every neighbour block's cells is too many; the
      // block's key range [nk << 3s, (nk + 1) << 3s) meets rank r's range when they overlap.
      std::set<int> want;
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int x = int(bx) + dx, y = int(by) + dy, z = int(bz) + dz;
            if (x < 0 || y < 0 || z < 0 || x >= int(nb) || y >= int(nb) || z >= int(nb)) continue;
            const uint64_t nk = mortonEncode(uint32_t(x), uint32_t(y), uint32_t(z));
            const uint64_t a = (nk << (3 * shift)) << 32, b = ((nk + 1) << (3 * shift)) << 32;
            for (int r = 0; r < ranks; ++r)
              if (r != me && split[r] < split[r + 1] && a < split[r + 1] && split[r] < b) want.insert(r);
          }
      int lo = -1, hi = -1;
      const bool any = neighbourRankSpan(split.data(), ranks, bk, shift, me, &lo, &hi);
      ASSERT_EQ(any, !want.empty());
      if (any) {
        ASSERT_EQ(lo, *want.begin());
        ASSERT_EQ(hi, *want.rbegin());
      }
      for (int r = 0; r < ranks; ++r) {
        if (r == me) continue;
        ASSERT_EQ(blockFacesRank(split.data(), ranks, bk, shift, r), want.count(r) == 1);
      }
    }
  }
}

TEST(HaloSelect, BlockTouchesAnyOfASortedList) {
  std::mt19937 rng(5);
  const int shift = 4;
  const uint32_t nb = kGridCells >> shift;
  std::uniform_int_distribution<uint32_t> ub(0, 20);
  std::vector<uint32_t> list;
  for (int i = 0; i < 200; ++i) list.push_back(mortonEncode(ub(rng), ub(rng), ub(rng)));
  std::sort(list.begin(), list.end());
  list.erase(std::unique(list.begin(), list.end()), list.end());
  const std::set<uint32_t> in(list.begin(), list.end());
  for (uint32_t x = 0; x < 23; ++x)
    for (uint32_t y = 0; y < 23; ++y)
      for (uint32_t z = 0; z < 23; ++z) {
        bool want = false;
        for (int d = 0; d < 27 && !want; ++d) {
          const int a = int(x) + d % 3 - 1, b = int(y) + (d / 3) % 3 - 1, c = int(z) + d / 9 - 1;
          if (a < 0 || b < 0 || c < 0 || a >= int(nb) || b >= int(nb) || c >= int(nb)) continue;
          want = in.count(mortonEncode(uint32_t(a), uint32_t(b), uint32_t(c))) > 0;
        }
        ASSERT_EQ(blockTouchesAny(list.data(), int(list.size()), mortonEncode(x, y, z), shift), want)
            << x << " " << y << " " << z;
      }
  EXPECT_FALSE(blockTouchesAny(list.data(), 0, list[0], shift));
}

// The CUDA backend sorts the owned particles while the ghost records are in flight and merges
// the sorted ghosts in afterwards (launchMergeOrder): every element's place is its index plus
// countBelow over the other run. The places must be a permutation giving exactly the order of
// one sort of both runs, also where keys repeat (one grid cell) and ids decide.
TEST(HaloSelect, MergeOfTwoSortedRunsIsTheSortOfBoth) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 40; ++trial) {
    const uint32_t n_own = trial == 0 ? 0 : uint32_t(rng() % 300);
    const uint32_t n_ghost = trial == 1 ? 0 : uint32_t(rng() % 120);
    std::uniform_int_distribution<uint32_t> key(0, trial % 2 ? 8 : 100000);  // few keys: ties
    std::vector<uint32_t> ids(n_own + n_ghost);
    for (uint32_t i = 0; i < ids.size(); ++i) ids[i] = i * 7u + 3u;
    std::shuffle(ids.begin(), ids.end(), rng);
    std::vector<uint32_t> keys(ids.size());
    for (auto& k : keys) k = key(rng);
    auto less = [&](uint32_t a, uint32_t b) {
      return sortKeyHD(keys[a], ids[a]) < sortKeyHD(keys[b], ids[b]);
    };
    // Owned run: indices 0..n_own-1 rearranged into sorted order (as sortOwned leaves them).
    std::vector<uint32_t> own(n_own);
    for (uint32_t i = 0; i < n_own; ++i) own[i] = i;
    std::sort(own.begin(), own.end(), less);
    std::vector<uint32_t> own_keys(n_own), own_ids(n_own);
    for (uint32_t i = 0; i < n_own; ++i) own_keys[i] = keys[own[i]], own_ids[i] = ids[own[i]];
    // Ghosts in arrival order (ids of ghost g at ghost_ids[g]); ghost_perm sorts them.
    std::vector<uint32_t> ghost_ids(ids.begin() + n_own, ids.end());
    std::vector<uint32_t> ghost_perm(n_ghost), ghost_keys(n_ghost);
    for (uint32_t j = 0; j < n_ghost; ++j) ghost_perm[j] = j;
    std::sort(ghost_perm.begin(), ghost_perm.end(),
              [&](uint32_t a, uint32_t b) { return less(n_own + a, n_own + b); });
    for (uint32_t j = 0; j < n_ghost; ++j) ghost_keys[j] = keys[n_own + ghost_perm[j]];

    const uint32_t none = 0xFFFFFFFFu;
    std::vector<uint32_t> merged(n_own + n_ghost, none);  // particle (original index) per place
    for (uint32_t t = 0; t < n_own; ++t) {
      const uint32_t d = t + countBelow(ghost_keys.data(), ghost_ids.data(), ghost_perm.data(),
                                        n_ghost, sortKeyHD(own_keys[t], own_ids[t]));
      ASSERT_EQ(merged.at(d), none);
      merged[d] = own[t];
    }
    for (uint32_t j = 0; j < n_ghost; ++j) {
      const uint32_t g = ghost_perm[j];
      const uint32_t d = j + countBelow(own_keys.data(), own_ids.data(), nullptr, n_own,
                                        sortKeyHD(ghost_keys[j], ghost_ids[g]));
      ASSERT_EQ(merged.at(d), none);
      merged[d] = n_own + g;
    }
    std::vector<uint32_t> want(ids.size());
    for (uint32_t i = 0; i < want.size(); ++i) want[i] = i;
    std::sort(want.begin(), want.end(), less);
    ASSERT_EQ(merged, want) << "trial " << trial << ": " << n_own << " owned, " << n_ghost
                            << " ghosts";
  }
}

// The CPU backend's merge (mergeSortedRuns): a sorted run followed by an unsorted one comes out
// in the order sortOrder gives both, ties in key included.
TEST(HaloSelect, CpuMergeOfASortedRunWithTheRestIsTheSortOfBoth) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 40; ++trial) {
    const std::size_t o = trial == 0 ? 0 : rng() % 300, g = trial == 1 ? 0 : rng() % 120;
    std::uniform_int_distribution<uint32_t> key(0, trial % 2 ? 8 : 100000);
    std::vector<uint32_t> keys(o + g), ids(o + g);
    for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = uint32_t(i * 7 + 3);
    std::shuffle(ids.begin(), ids.end(), rng);
    for (auto& k : keys) k = key(rng);
    // [0, o) into (key, id) order, as sortOwned leaves the owned particles.
    std::vector<uint32_t> idx(o);
    for (std::size_t i = 0; i < o; ++i) idx[i] = uint32_t(i);
    std::sort(idx.begin(), idx.end(), [&](uint32_t a, uint32_t b) {
      return sortKeyHD(keys[a], ids[a]) < sortKeyHD(keys[b], ids[b]);
    });
    std::vector<uint32_t> k2(keys), i2(ids);
    for (std::size_t i = 0; i < o; ++i) k2[i] = keys[idx[i]], i2[i] = ids[idx[i]];
    ASSERT_EQ(mergeSortedRuns(k2, i2, o, o + g), sortOrder(k2, i2))
        << "trial " << trial << ": " << o << " sorted, " << g << " not";
  }
}

}  // namespace
