#include "dist/decomposition.h"

#include <algorithm>

#include "core/mpi_check.h"

namespace sph {

Decomposition::Decomposition(MPI_Comm comm, CommStats* stats) : m_comm(comm), m_stats(stats) {
  MPI_CHECK(MPI_Comm_rank(comm, &m_rank));
  MPI_CHECK(MPI_Comm_size(comm, &m_size));
  m_split.assign(m_size + 1, kSortKeyEnd);
  m_split[0] = 0;
}

void Decomposition::balance(const std::vector<SortKey>& local,
                            const std::vector<std::uint32_t>& weights) {
  const double t0 = commClock();
  // Keys sorted with their weights; below[i] = weight of the first i keys.
  std::vector<std::uint32_t> order(local.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = std::uint32_t(i);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return local[a] < local[b]; });
  std::vector<SortKey> sorted(local.size());
  std::vector<long long> below(local.size() + 1, 0);
  for (std::size_t i = 0; i < order.size(); ++i) {
    sorted[i] = local[order[i]];
    below[i + 1] = below[i] + (weights.empty() ? 1 : (long long)weights[order[i]]);
  }
  long long n_local = below.back(), n = 0;
  MPI_CHECK(MPI_Allreduce(&n_local, &n, 1, MPI_LONG_LONG, MPI_SUM, m_comm));
  const int ns = m_size - 1;
  // Splitter r (1..P-1) is the sort key at global position t_r = floor(r N / P): the smallest v
  // with count(keys <= v) >= t_r + 1. Bisection on [0, 2^62) for all splitters at once.
  std::vector<SortKey> lo(ns, 0), hi(ns, kSortKeyEnd);
  std::vector<long long> target(ns), cnt(ns), sum(ns);
  for (int r = 0; r < ns; ++r) target[r] = (long long)(r + 1) * n / m_size + 1;
  for (int it = 0; it < 63 && ns > 0; ++it) {
    for (int r = 0; r < ns; ++r) {
      const SortKey mid = lo[r] + (hi[r] - lo[r]) / 2;
      cnt[r] = below[std::size_t(std::upper_bound(sorted.begin(), sorted.end(), mid) - sorted.begin())];
    }
    MPI_CHECK(MPI_Allreduce(cnt.data(), sum.data(), ns, MPI_LONG_LONG, MPI_SUM, m_comm));
    for (int r = 0; r < ns; ++r) {
      if (lo[r] >= hi[r]) continue;
      const SortKey mid = lo[r] + (hi[r] - lo[r]) / 2;
      if (sum[r] >= target[r]) hi[r] = mid;
      else lo[r] = mid + 1;
    }
  }
  // lo == hi == kSortKeyEnd when the target lies past the last particle (more ranks than
  // particles): those ranks own an empty range.
  for (int r = 0; r < ns; ++r) m_split[r + 1] = lo[r];
  m_split[0] = 0;
  m_split[m_size] = kSortKeyEnd;
  ++m_rebalances;
  if (m_stats) m_stats->seconds += commClock() - t0;
}

double Decomposition::imbalance(std::uint64_t local_count) const {
  const double t0 = commClock();
  // One collective per step: every rank's load, then max and sum here (same on every rank).
  const long long c = (long long)local_count;
  std::vector<long long> all(std::size_t(m_size), 0);
  MPI_CHECK(MPI_Allgather(&c, 1, MPI_LONG_LONG, all.data(), 1, MPI_LONG_LONG, m_comm));
  long long mx = 0, sum = 0;
  for (long long v : all) mx = std::max(mx, v), sum += v;
  if (m_stats) m_stats->seconds += commClock() - t0;
  if (sum == 0) return 0.0;
  return double(mx) / (double(sum) / double(m_size)) - 1.0;
}

int Decomposition::owner(SortKey k) const {
  // Last rank whose begin <= k (empty ranges repeat a splitter; the last of them owns it).
  const auto it = std::upper_bound(m_split.begin() + 1, m_split.end() - 1, k);
  return int(it - (m_split.begin() + 1));
}

void Decomposition::ranksOverlapping(SortKey a, SortKey b, std::vector<int>& out) const {
  out.clear();
  if (a >= b) return;
  const int first = owner(a), last = owner(b - 1);
  for (int r = first; r <= last; ++r)
    if (m_split[r] < m_split[r + 1]) out.push_back(r);
}

}  // namespace sph
