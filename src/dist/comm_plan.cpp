#include "dist/comm_plan.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/mpi_check.h"

namespace sph {

namespace {

constexpr int kPlanTag = 7301;

void offsetsOf(const std::vector<std::int64_t>& counts, std::vector<std::int64_t>& offsets) {
  offsets.assign(counts.size() + 1, 0);
  for (std::size_t r = 0; r < counts.size(); ++r) offsets[r + 1] = offsets[r] + counts[r];
}

int mpiCount(std::int64_t n) {
  if (n > std::numeric_limits<int>::max())
    throw MpiError("rank " + std::to_string(mpiRank()) + ": message of " + std::to_string(n) +
                   " words exceeds the MPI count limit");
  return int(n);
}

}  // namespace

double commClock() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void CommPlan::build(MPI_Comm comm, const std::vector<std::uint32_t>& export_index,
                     const std::vector<int>& export_rank, CommStats* stats) {
  const double t0 = commClock();
  m_comm = comm;
  m_stats = stats;
  int size = 1;
  MPI_CHECK(MPI_Comm_size(comm, &size));
  m_send_counts.assign(size, 0);
  for (int r : export_rank) ++m_send_counts.at(r);
  offsetsOf(m_send_counts, m_send_offsets);
  // Counting sort by destination (stable): the export permutation.
  m_export_index.resize(export_index.size());
  std::vector<std::int64_t> pos(m_send_offsets.begin(), m_send_offsets.end() - 1);
  for (std::size_t k = 0; k < export_index.size(); ++k)
    m_export_index[pos[export_rank[k]]++] = export_index[k];
  m_num_export = m_export_index.size();
  m_recv_counts.assign(size, 0);
  MPI_CHECK(MPI_Alltoall(m_send_counts.data(), 1, MPI_INT64_T, m_recv_counts.data(), 1,
                         MPI_INT64_T, comm));
  offsetsOf(m_recv_counts, m_recv_offsets);
  m_num_import = std::size_t(m_recv_offsets.back());
  if (m_stats) m_stats->seconds += commClock() - t0;
}

void CommPlan::buildFromCounts(MPI_Comm comm, const std::vector<std::int64_t>& send_counts,
                               CommStats* stats) {
  const double t0 = commClock();
  m_comm = comm;
  m_stats = stats;
  m_send_counts = send_counts;
  offsetsOf(m_send_counts, m_send_offsets);
  m_export_index.clear();
  m_num_export = std::size_t(m_send_offsets.back());
  m_recv_counts.assign(send_counts.size(), 0);
  MPI_CHECK(MPI_Alltoall(m_send_counts.data(), 1, MPI_INT64_T, m_recv_counts.data(), 1,
                         MPI_INT64_T, comm));
  offsetsOf(m_recv_counts, m_recv_offsets);
  m_num_import = std::size_t(m_recv_offsets.back());
  if (m_stats) m_stats->seconds += commClock() - t0;
}

CommPlan CommPlan::filtered(const std::vector<char>& keep_export,
                            const std::vector<char>& keep_import) const {
  CommPlan p;
  p.m_comm = m_comm;
  p.m_stats = m_stats;
  const std::size_t size = m_send_counts.size();
  p.m_send_counts.assign(size, 0);
  p.m_recv_counts.assign(size, 0);
  for (std::size_t r = 0; r < size; ++r) {
    for (std::int64_t k = m_send_offsets[r]; k < m_send_offsets[r + 1]; ++k)
      if (keep_export[k]) {
        p.m_export_index.push_back(m_export_index[k]);
        ++p.m_send_counts[r];
      }
    for (std::int64_t k = m_recv_offsets[r]; k < m_recv_offsets[r + 1]; ++k)
      p.m_recv_counts[r] += keep_import[k] ? 1 : 0;
  }
  offsetsOf(p.m_send_counts, p.m_send_offsets);
  offsetsOf(p.m_recv_counts, p.m_recv_offsets);
  p.m_num_export = p.m_export_index.size();
  p.m_num_import = std::size_t(p.m_recv_offsets.back());
  return p;
}

int CommPlan::importRank(std::size_t k) const {
  const auto it = std::upper_bound(m_recv_offsets.begin(), m_recv_offsets.end(), std::int64_t(k));
  return int(it - m_recv_offsets.begin()) - 1;
}

void CommPlan::exchangePacked(const std::vector<std::uint32_t>& send, int words,
                              std::vector<std::uint32_t>& recv) const {
  recv.resize(m_num_import * std::size_t(words));
  exchangeRaw(send.data(), words, recv.data());
}

void CommPlan::exchangeRaw(const std::uint32_t* send, int words, std::uint32_t* recv) const {
  Pending x;
  postReceives(words, recv, x);
  postSends(send, words, x);
  wait(x);
}

void CommPlan::postReceives(int words, std::uint32_t* recv, Pending& x) const {
  if (x.t0 == 0) x.t0 = commClock();
  const int size = int(m_send_counts.size());
  for (int r = 0; r < size; ++r) {
    if (m_recv_counts[r] == 0) continue;
    x.requests.emplace_back();
    MPI_CHECK(MPI_Irecv(recv + m_recv_offsets[r] * words,
                        mpiCount(m_recv_counts[r] * words), MPI_UINT32_T, r, kPlanTag, m_comm,
                        &x.requests.back()));
  }
}

void CommPlan::postSends(const std::uint32_t* send, int words, Pending& x) const {
  const int size = int(m_send_counts.size());
  for (int r = 0; r < size; ++r) {
    if (m_send_counts[r] == 0) continue;
    x.requests.emplace_back();
    MPI_CHECK(MPI_Isend(send + m_send_offsets[r] * words,
                        mpiCount(m_send_counts[r] * words), MPI_UINT32_T, r, kPlanTag, m_comm,
                        &x.requests.back()));
    if (m_stats) {
      m_stats->bytes_sent += std::uint64_t(m_send_counts[r]) * words * 4;
      m_stats->messages += 1;
    }
  }
}

void CommPlan::test(Pending& x) const {
  if (x.requests.empty()) return;
  int done = 0;
  MPI_CHECK(MPI_Testall(int(x.requests.size()), x.requests.data(), &done, MPI_STATUSES_IGNORE));
}

void CommPlan::wait(Pending& x) const {
  if (!x.requests.empty())
    MPI_CHECK(MPI_Waitall(int(x.requests.size()), x.requests.data(), MPI_STATUSES_IGNORE));
  x.requests.clear();
  if (m_stats) m_stats->seconds += commClock() - x.t0;
}

void CommPlan::exchange(const FieldSet& fields) const {
  const std::size_t nf = fields.size(), ne = m_export_index.size();
  std::vector<std::uint32_t> send(ne * nf), recv;
  for (std::size_t e = 0; e < ne; ++e)
    for (std::size_t f = 0; f < nf; ++f) send[e * nf + f] = fields.src(f)[m_export_index[e]];
  exchangePacked(send, int(nf), recv);
  for (std::size_t f = 0; f < nf; ++f) {
    std::uint32_t* d = fields.dst(f, m_num_import);
    for (std::size_t i = 0; i < m_num_import; ++i) d[i] = recv[i * nf + f];
  }
}

}  // namespace sph
