// The thin MPI exchange layer under migration and halo (Cabana's Distributor/Halo idea): a plan
// says which local elements go to which rank, as counts, offsets and a permutation, and is built
// once per sort; every field is then moved with the same plan. Vocabulary: owned (this rank's
// particles), ghost (copies of other ranks' particles), export (local elements sent),
// import (elements received). Imports are ordered by source rank, then in the sender's order.
#pragma once

#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <vector>

namespace sph {

// Bytes, messages and wall time of everything exchanged through plans (for the run summary).
struct CommStats {
  std::uint64_t bytes_sent = 0;
  std::uint64_t messages = 0;
  double seconds = 0;  // wall time inside exchanges and collectives of the dist/ layer
};

// 4-byte fields moved together in one message per peer: add(src, dst) pairs.
class FieldSet {
 public:
  template <class T>
  FieldSet& add(const std::vector<T>& src, std::vector<T>& dst) {
    static_assert(sizeof(T) == 4, "plans move 4-byte fields");
    m_src.push_back(reinterpret_cast<const std::uint32_t*>(src.data()));
    m_dst.push_back([&dst](std::size_t n) {
      dst.resize(n);
      return reinterpret_cast<std::uint32_t*>(dst.data());
    });
    return *this;
  }
  std::size_t size() const { return m_src.size(); }
  const std::uint32_t* src(std::size_t f) const { return m_src[f]; }
  std::uint32_t* dst(std::size_t f, std::size_t n) const { return m_dst[f](n); }

 private:
  std::vector<const std::uint32_t*> m_src;
  std::vector<std::function<std::uint32_t*(std::size_t)>> m_dst;
};

class CommPlan {
 public:
  // Element export_index[k] goes to rank export_rank[k]. Collective: one MPI_Alltoall of counts.
  // The exports are regrouped by destination rank (stable), so exportIndex() differs from the
  // input order when ranks are not ascending.
  void build(MPI_Comm comm, const std::vector<std::uint32_t>& export_index,
             const std::vector<int>& export_rank, CommStats* stats = nullptr);
  // A plan from counts alone: the caller's export buffer is already grouped by destination rank
  // (ascending), send_counts[r] elements for rank r. Collective: one MPI_Alltoall.
  void buildFromCounts(MPI_Comm comm, const std::vector<std::int64_t>& send_counts,
                       CommStats* stats = nullptr);
  // A sub-plan of this one without communication: keeps export k where keep_export[k] and
  // import k where keep_import[k]; both sides must apply the same rule to the same elements.
  CommPlan filtered(const std::vector<char>& keep_export, const std::vector<char>& keep_import) const;

  std::size_t numExport() const { return m_num_export; }
  std::size_t numImport() const { return m_num_import; }
  const std::vector<std::uint32_t>& exportIndex() const { return m_export_index; }
  const std::vector<std::int64_t>& sendCounts() const { return m_send_counts; }
  const std::vector<std::int64_t>& recvCounts() const { return m_recv_counts; }
  // Source rank of import k.
  int importRank(std::size_t k) const;

  // Sends src[exportIndex()] of every field of `fields` and receives the imports into the
  // fields' destinations (resized to numImport()). Non-blocking point-to-point to the peers
  // with non-zero counts, then one wait.
  void exchange(const FieldSet& fields) const;
  // Same with values already packed in export order, `words` 4-byte words per element.
  void exchangePacked(const std::vector<std::uint32_t>& send, int words,
                      std::vector<std::uint32_t>& recv) const;
  // The same over raw buffers (e.g. a backend's pinned staging): send holds numExport() x words
  // grouped by destination rank, recv has room for numImport() x words.
  void exchangeRaw(const std::uint32_t* send, int words, std::uint32_t* recv) const;
  // exchangeRaw in three calls, for work between them (the rest of a pass while a refresh is in
  // flight): the receives are posted first, the sends once the buffer is ready, then one wait.
  // The buffers must stay untouched until wait() returns. Several plans may share one Pending
  // (one wait): messages between two ranks then match in the order both sides post them (MPI's
  // non-overtaking rule), so every rank must post the plans in the same order.
  struct Pending {
    std::vector<MPI_Request> requests;
    double t0 = 0;
  };
  void postReceives(int words, std::uint32_t* recv, Pending& x) const;
  void postSends(const std::uint32_t* send, int words, Pending& x) const;
  void wait(Pending& x) const;
  // Lets the requests progress without waiting (MPI_Testall), from the thread that posted them.
  void test(Pending& x) const;

 private:
  MPI_Comm m_comm = MPI_COMM_NULL;
  CommStats* m_stats = nullptr;
  std::vector<std::uint32_t> m_export_index;
  std::vector<std::int64_t> m_send_counts, m_send_offsets;  // per rank, in elements
  std::vector<std::int64_t> m_recv_counts, m_recv_offsets;
  std::size_t m_num_export = 0, m_num_import = 0;
};

// Seconds on a steady clock (for CommStats).
double commClock();

}  // namespace sph
