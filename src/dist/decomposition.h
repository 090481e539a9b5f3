// Domain decomposition over MPI ranks by Z-order key ranges (DESIGN.md step 2). Particles are
// ordered by their sort key (Morton key, id); rank r owns the contiguous range
// [splitter(r), splitter(r + 1)). Ordering by (key, id) rather than key alone lets a range end
// inside one key, so the balance is exact even when many particles share a key.
#pragma once

#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "dist/comm_plan.h"

namespace sph {

using SortKey = std::uint64_t;  // (Morton key << 32) | id, below 2^62
constexpr SortKey kSortKeyEnd = SortKey(1) << 62;

inline SortKey sortKey(std::uint32_t key, std::uint32_t id) {
  return (SortKey(key) << 32) | SortKey(id);
}
// All sort keys of particles with Morton key in [key_begin, key_end).
inline SortKey sortKeyOfKey(std::uint64_t key) { return SortKey(key) << 32; }

class Decomposition {
 public:
  // Every rank owns nothing but rank 0, which owns everything, until balance() runs.
  Decomposition(MPI_Comm comm, CommStats* stats = nullptr);

  // Exact balance: splitters at the global ranks floor(r N / P) of the sort keys, found by a
  // bisection on the 62-bit key space (62 all-reduces of P - 1 counts; no histogram, no
  // gathering of keys). Afterwards every rank owns floor(N/P) or ceil(N/P) particles.
  // Collective; `local` are this rank's sort keys (any order). With `weights` (one per key,
  // integers, so that every rank takes the same decisions) the weighted load is split instead:
  // rank r's range ends where the weight below it first reaches (r + 1) W / P.
  void balance(const std::vector<SortKey>& local, const std::vector<std::uint32_t>& weights = {});

  // max_r(load_r) / mean(load) - 1 over the ranks (0 when there is no load). Collective.
  double imbalance(std::uint64_t local_load) const;

  int owner(SortKey k) const;
  SortKey begin(int rank) const { return m_split[rank]; }
  SortKey end(int rank) const { return m_split[rank + 1]; }
  // Ranks (ascending) whose range intersects [a, b).
  void ranksOverlapping(SortKey a, SortKey b, std::vector<int>& out) const;
  const std::vector<SortKey>& splitters() const { return m_split; }  // size P + 1
  int rank() const { return m_rank; }
  int size() const { return m_size; }
  MPI_Comm comm() const { return m_comm; }
  long long rebalances() const { return m_rebalances; }

 private:
  MPI_Comm m_comm;
  CommStats* m_stats;
  int m_rank = 0, m_size = 1;
  std::vector<SortKey> m_split;  // m_split[0] = 0, m_split[P] = kSortKeyEnd
  long long m_rebalances = 0;
};

}  // namespace sph
