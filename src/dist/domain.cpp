#include "dist/domain.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "core/log.h"
#include "core/mpi_check.h"

namespace sph {

Domain::Domain(MPI_Comm comm) {
  if (comm == MPI_COMM_NULL) return;
  MPI_CHECK(MPI_Comm_dup(comm, &m_comm));
  MPI_CHECK(MPI_Comm_set_errhandler(m_comm, MPI_ERRORS_RETURN));
  MPI_CHECK(MPI_Comm_rank(m_comm, &m_rank));
  MPI_CHECK(MPI_Comm_size(m_comm, &m_size));
  m_decomp = std::make_unique<Decomposition>(m_comm, &m_comm_stats);
}

Domain::~Domain() {
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized && m_comm != MPI_COMM_NULL) MPI_Comm_free(&m_comm);
}

void Domain::setWallWeight(double wall_weight) {
  m_wall_weight = std::uint32_t(std::lround(1000.0 * std::clamp(wall_weight, 0.0, 1.0)));
}

std::vector<std::uint32_t> Domain::weights(const std::vector<std::uint8_t>& wall) const {
  std::vector<std::uint32_t> w(wall.size());
  for (std::size_t i = 0; i < wall.size(); ++i) w[i] = wall[i] ? m_wall_weight : m_fluid_weight;
  return w;
}

void Domain::balance(const std::vector<SortKey>& local, const std::vector<std::uint8_t>& wall) {
  m_owned_walls = std::size_t(std::count(wall.begin(), wall.end(), std::uint8_t(1)));
  if (distributed()) m_decomp->balance(local, weights(wall));
}

void Domain::appendArrivals(Backend& b, const Arrivals* arrivals) {
  if (!arrivals || arrivals->records.empty()) return;
  if (!distributed()) {
    b.appendOwned(arrivals->records.data(), arrivals->records.size());
    return;
  }
  // Every rank holds the same list: each appends the records whose sort key it owns.
  std::vector<ParticleRecord> mine;
  for (std::size_t k = 0; k < arrivals->records.size(); ++k)
    if (m_decomp->owner(arrivals->keys[k]) == m_rank) mine.push_back(arrivals->records[k]);
  if (mine.empty()) return;
  ParticleRecord* in = inbox(b, mine.size());
  std::copy(mine.begin(), mine.end(), in);
  b.appendOwned(in, mine.size());
}

bool Domain::redistribute(Backend& b, double rebalance_threshold, long long step,
                          const Arrivals* arrivals, const std::function<void()>& during_exchange) {
  if (!distributed()) {
    if (!m_open) {
      b.buildNeighbours();
      return false;
    }
    // The stages with one rank's split: what leaves the domain is dropped, the arrivals are
    // appended, and the compacting sort orders the rest by (key, id) as buildNeighbours would.
    static const std::vector<std::uint64_t> kOneRank{0, kSortKeyEnd};
    b.assignOwners(kOneRank, 0);
    m_removed += b.removedCount();
    appendArrivals(b, arrivals);
    b.sortParticles();
    return false;
  }
  ++m_stats.steps;
  const double t0 = commClock();
  migrate(b, b.assignOwners(m_decomp->splitters(), m_rank));
  m_removed += b.removedCount();
  appendArrivals(b, arrivals);
  const double imb = m_decomp->imbalance(load(b.ownedCount()));
  if (imb > rebalance_threshold) {
    // Rare: the owned sort keys come to the host once for the bisection of the splitters. The
    // migrants that just left are still in the backend's arrays: compact first (the sort), so
    // that the second assignment sees the owned particles only (owners under the old ranges are
    // all this rank: no migrants).
    b.sortParticles();
    b.assignOwners(m_decomp->splitters(), m_rank);
    std::vector<SortKey> keys;
    std::vector<std::uint8_t> wall;
    b.ownedSortKeys(keys, wall);
    m_decomp->balance(keys, weights(wall));
    migrate(b, b.assignOwners(m_decomp->splitters(), m_rank));
    ++m_stats.rebalances;
    const double after = m_decomp->imbalance(load(b.ownedCount()));
    logInfo(fmt::format("step {}: load imbalance {:.1f}% > {:.1f}%: rebalanced the key ranges "
                        "over {} ranks (now {:.2f}%)",
                        step, 100.0 * imb, 100.0 * rebalance_threshold, m_size, 100.0 * after));
  }
  const double t1 = commClock();
  m_stats.t_migrate += t1 - t0;
  const bool ran = buildHalo(b, during_exchange);
  const double t2 = commClock();
  m_stats.t_halo += t2 - t1;
  b.sortParticles();
  m_stats.t_sort += commClock() - t2;
  m_stats.interior_pieces += b.interiorPieces();
  m_stats.pieces += b.numPieces();
  return ran;
}

void Domain::migrate(Backend& b, std::size_t num_migrants) {
  // The backend packed its migrants in index order with the destination in aux; grouping them
  // by destination is a counting sort of those few records, for one message per peer.
  const ParticleRecord* r = b.packMigrants();
  std::vector<std::int64_t> counts(m_size, 0), at(m_size + 1, 0);
  for (std::size_t k = 0; k < num_migrants; ++k) {
    ++counts.at(r[k].aux);
    m_owned_walls -= baseKind(r[k].kind) != kFluid;
  }
  for (int q = 0; q < m_size; ++q) at[q + 1] = at[q] + counts[q];
  m_send.resize(num_migrants);
  for (std::size_t k = 0; k < num_migrants; ++k) m_send[at[r[k].aux]++] = r[k];
  CommPlan plan;
  plan.buildFromCounts(m_comm, counts, &m_comm_stats);
  const std::size_t n_in = plan.numImport();
  ParticleRecord* in = inbox(b, n_in);
  const std::uint64_t before = m_comm_stats.bytes_sent;
  plan.exchangeRaw(reinterpret_cast<const std::uint32_t*>(m_send.data()), kRecordWords,
                   reinterpret_cast<std::uint32_t*>(in));
  m_stats.mpi_migrants += m_comm_stats.bytes_sent - before;
  m_stats.migrants += num_migrants;
  for (std::size_t k = 0; k < n_in; ++k) m_owned_walls += baseKind(in[k].kind) != kFluid;
  b.appendOwned(in, n_in);
}

ParticleRecord* Domain::inbox(Backend& b, std::size_t n) {
  // Received straight into the backend's (pinned) buffer where it has one: no host copy.
  if (ParticleRecord* in = b.recordInbox(n)) return in;
  m_recv.resize(n);
  return m_recv.data();
}

bool Domain::buildHalo(Backend& b, const std::function<void()>& during_exchange) {
  // Blocks facing each peer, sorted and distinct, go to that peer; what comes back are the
  // peer's occupied blocks facing this rank, and the particles touching them are its ghosts.
  int lo = -1, hi = -1;
  b.haloCandidates(&lo, &hi);
  std::vector<std::int64_t> counts(m_size, 0);
  std::vector<std::uint32_t> send, blocks;
  for (int r = std::max(lo, 0); r <= hi; ++r) {
    if (r == m_rank) continue;
    b.facingBlocks(r, blocks);
    counts[r] = std::int64_t(blocks.size());
    send.insert(send.end(), blocks.begin(), blocks.end());
  }
  CommPlan bp;
  bp.buildFromCounts(m_comm, counts, &m_comm_stats);
  std::vector<std::uint32_t> recv(bp.numImport());
  std::uint64_t before = m_comm_stats.bytes_sent;
  bp.exchangeRaw(send.data(), 1, recv.data());
  m_stats.mpi_control += m_comm_stats.bytes_sent - before;

  b.clearExports();
  std::vector<std::int64_t> fluid(m_size, 0), wall(m_size, 0);
  std::size_t at = 0;
  for (int q = 0; q < m_size; ++q) {
    const std::size_t c = std::size_t(bp.recvCounts()[q]);
    if (c == 0) continue;
    blocks.assign(recv.begin() + std::ptrdiff_t(at), recv.begin() + std::ptrdiff_t(at + c));
    at += c;
    const auto fw = b.selectExports(blocks);
    fluid[q] = std::int64_t(fw.first);
    wall[q] = std::int64_t(fw.second);
  }
  m_fluid_plan.buildFromCounts(m_comm, fluid, &m_comm_stats);
  m_wall_plan.buildFromCounts(m_comm, wall, &m_comm_stats);
  const ParticleRecord* out = b.packExports();
  const std::size_t nf = m_fluid_plan.numImport(), nw = m_wall_plan.numImport();
  ParticleRecord* in = inbox(b, nf + nw);
  before = m_comm_stats.bytes_sent;
  // Both lists' messages in flight together: one wait.
  CommPlan::Pending x;
  m_fluid_plan.postReceives(kRecordWords, reinterpret_cast<std::uint32_t*>(in), x);
  m_wall_plan.postReceives(kRecordWords, reinterpret_cast<std::uint32_t*>(in + nf), x);
  m_fluid_plan.postSends(reinterpret_cast<const std::uint32_t*>(out), kRecordWords, x);
  m_wall_plan.postSends(reinterpret_cast<const std::uint32_t*>(out + m_fluid_plan.numExport()),
                        kRecordWords, x);
  // With overlap, while the records are in flight: the owned particles are sorted (CUDA:
  // queued on the device) and the caller's interior work runs; the backend lets the messages
  // progress meanwhile. The sort after appendGhosts merges the ghosts in.
  bool ran = false;
  if (m_overlap) {
    b.setPassProgress([&] { m_fluid_plan.test(x); });
    b.sortOwned();
    if (during_exchange) {
      during_exchange();
      ran = true;
    }
    b.setPassProgress({});
  }
  m_fluid_plan.wait(x);
  m_stats.mpi_ghosts += m_comm_stats.bytes_sent - before;
  m_num_ghosts = nf + nw;
  m_stats.ghosts += m_num_ghosts;
  b.appendGhosts(in, nf, nw);
  return ran;
}

void Domain::refresh(Backend& b, HaloField f, const std::function<void()>& rest) {
  if (!distributed()) {
    if (rest) rest();
    return;
  }
  const double t0 = commClock();
  const CommPlan& plan = f == HaloField::kWallRhoP ? m_wall_plan : m_fluid_plan;
  const int w = haloFieldWords(f);
  // The inbox first: taking it may wait for the last refresh's copy in, which is long done;
  // after packRefresh it would also wait for this pack's copy out, before rest() is queued.
  const std::size_t n_in = plan.numImport() * std::size_t(w);
  std::uint32_t* in = b.refreshInbox(n_in);
  if (!in) {
    m_refresh.resize(n_in);
    in = m_refresh.data();
  }
  std::size_t words = 0;
  const std::uint32_t* send = b.packRefresh(f, &words);
  const std::uint64_t before = m_comm_stats.bytes_sent;
  CommPlan::Pending x;
  plan.postReceives(w, in, x);
  const bool async = b.packsAsync();
  if (!async) plan.postSends(send, w, x);
  double t_rest = 0;
  if (rest) {
    const double r0 = commClock();
    b.setPassProgress([&] { plan.test(x); });
    rest();
    b.setPassProgress({});
    t_rest = commClock() - r0;
  }
  if (async) {
    b.refreshPacked();
    plan.postSends(send, w, x);
  }
  plan.wait(x);
  m_stats.mpi_refresh += m_comm_stats.bytes_sent - before;
  b.unpackRefresh(f, in, n_in);
  m_stats.t_refresh += commClock() - t0 - t_rest;
}

void Domain::maxAll(float* v, int n) const {
  if (!distributed()) return;
  std::vector<float> out(std::size_t(n), 0.0f);
  MPI_CHECK(MPI_Allreduce(v, out.data(), n, MPI_FLOAT, MPI_MAX, m_comm));
  std::copy(out.begin(), out.end(), v);
}

double Domain::maxAll(double v) const {
  if (!distributed()) return v;
  double out = 0;
  MPI_CHECK(MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_MAX, m_comm));
  return out;
}

long long Domain::sumAll(long long v) const {
  if (!distributed()) return v;
  long long out = 0;
  MPI_CHECK(MPI_Allreduce(&v, &out, 1, MPI_LONG_LONG, MPI_SUM, m_comm));
  return out;
}

int Domain::firstFlagged(bool flagged) const {
  if (!distributed()) return flagged ? 0 : 1;
  int mine = flagged ? m_rank : m_size, first = m_size;
  MPI_CHECK(MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, m_comm));
  return first;
}

}  // namespace sph
