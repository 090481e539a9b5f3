// Host implementation of the neighbour structure (paper 3.1-3.2): keys, stable sort of
// (key, index), block list and its split into pieces of at most N particles. The CUDA backend
// must produce exactly the same arrays; tests compare them.
#pragma once

#include <cstdint>
#include <vector>

#include "backend/backend.h"
#include "core/particle_store.h"

namespace sph {

void computeKeys(const MortonTables& tables, const GridParams& grid, const ParticleStore& s,
                 std::vector<uint32_t>& keys);

// Stable ascending order of the keys (what CUB's LSD radix sort of (key, index) gives).
std::vector<uint32_t> sortOrder(const std::vector<uint32_t>& keys);
// Ascending (key, id) order: equal keys ordered by particle id (what the backends use, so the
// order does not depend on the order before the sort; MPI ranks rely on it).
std::vector<uint32_t> sortOrder(const std::vector<uint32_t>& keys, const std::vector<uint32_t>& ids);

// The order of particles [0, n) by (key, id) when [0, o) is in that order already (the owned
// particles after sortOwned) and [o, n) is not (the ghosts): perm[k] = the index at place k.
std::vector<uint32_t> mergeSortedRuns(const std::vector<uint32_t>& keys,
                                      const std::vector<uint32_t>& ids, std::size_t o,
                                      std::size_t n);

// Block list from sorted keys: occupied blocks (ascending keys), their starts, and pieces.
void buildBlockList(const std::vector<uint32_t>& sorted_keys, int block_shift, int max_per_piece,
                    BlockList& out);

}  // namespace sph
