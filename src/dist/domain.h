// The domain decomposition of one simulation over the ranks of a communicator, run on each
// rank's backend (its device for CUDA). One rank is the case with nothing to exchange:
// redistribute() is then the backend's plain sort and block list, refresh() does nothing.
// Open scenes (emitters or domain.outflow = "remove", setOpen) change the particle count: on one
// rank redistribute() then runs the stages with the trivial split (owners, arrivals appended,
// the compacting sort), which is bitwise the plain sort of the same particles; closed scenes
// keep the plain sort and pay nothing.
// Step order on every rank (collective; backend.h names the stages):
//   1 owners     keys of the owned particles, owner rank by binary search in the splitters;
//                the ghosts of the last step are dropped            (backend.assignOwners)
//                With domain.outflow = "remove" fluid outside the domain is dropped here.
//   2 migrate    migrants packed on the device -> grouped by destination on the host ->
//                exchanged -> appended as owned (packMigrants, appendOwned); then the arrivals
//                (new particles of the emitters, the same list on every rank) whose (key, id)
//                this rank owns are appended (appendOwned: no communication); a rebalance
//                (max/mean load - 1 > distribution.rebalance_threshold) downloads the owned sort
//                keys once, moves the splitters and migrates again
//   3 halo       candidates (blocks with a neighbour block in another rank's range); for each
//                peer the sorted blocks facing it are exchanged; the particles whose block
//                touches a block the peer occupies are its ghosts, fluid and walls in two lists
//                (haloCandidates, facingBlocks, selectExports)
//   4 ghosts     packed, exchanged, appended with kGhostFlag (packExports, appendGhosts)
//   5 sort       owned + ghosts by (key, id) and the block list: every rank holds its particles
//                plus ghosts in the global order restricted to them, so the sums run over the
//                same neighbours in the same order as on one rank   (sortParticles). With
//                overlap the owned half is sorted while the ghost records of step 4 are in
//                flight (sortOwned), the caller's work on the interior pieces runs then too
//                (redistribute's `during_exchange`: the summed fluid density), and
//                sortParticles sorts the ghosts and merges them in.
//   then, from the solver: density passes with refresh(kFluidRhoP) after the fluid density and
//   refresh(kWallRhoP) after the wall pressure; PCISPH also refresh(kFluidPredicted) after each
//   predict; dt and the guards are global decisions (maxAll, firstFlagged).
// Overlap (distribution.overlap, default on): the owned sort and the interior pieces' fluid
// density run during the ghost exchange (step 5), and a pass whose values the peers wait for
// runs over
// the pieces holding exports first (Pieces::kExporting); their refresh words are packed and
// sent, and the rest of the pass (Pieces::kRest) runs while the messages are in flight
// (refresh(b, f, rest)). On CUDA the words leave on a second stream while the rest's kernels run;
// on the CPU the sends are posted before the rest is computed. A rank then waits only for the
// peers' exporting pieces, not for their whole pass: a pass that loads the ranks unevenly (walls)
// no longer makes the others wait, only the step's total does.
// Only packed records, refresh words, block lists and counts cross PCIe and MPI. Plans are
// counts per peer (CommPlan::buildFromCounts) over buffers the backend packed in rank order;
// receives land in the backend's inboxes (pinned for CUDA: no host copy before the upload).
#pragma once

#include <mpi.h>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "dist/comm_plan.h"
#include "dist/decomposition.h"

namespace sph {

class Domain {
 public:
  // comm == MPI_COMM_NULL: one rank and no MPI call at all (tests without MPI_Init). Otherwise a
  // private duplicate of comm whose errors come back to MPI_CHECK (which names the rank).
  explicit Domain(MPI_Comm comm);
  ~Domain();
  Domain(const Domain&) = delete;
  Domain& operator=(const Domain&) = delete;

  int rank() const { return m_rank; }
  int size() const { return m_size; }
  bool distributed() const { return m_size > 1; }
  MPI_Comm comm() const { return m_comm; }
  const Decomposition* decomposition() const { return m_decomp.get(); }

  // The load of a particle when key ranges are balanced: a fluid particle counts 1, a wall
  // particle wall_weight (distribution.wall_weight; walls only take part in the wall-pressure
  // pass). Integer weights (x 1000), so that every rank takes the same bisection decisions.
  void setWallWeight(double wall_weight);
  // Key ranges balanced over every rank's sort keys (host; at the start and after a restart);
  // wall[i] says whether particle i is a wall particle. These are the particles this rank then
  // uploads.
  void balance(const std::vector<SortKey>& local, const std::vector<std::uint8_t>& wall);
  // New particles entering the run this step (src/solver/emission.h): records and their sort keys
  // (key, id), the same on every rank.
  struct Arrivals {
    std::vector<ParticleRecord> records;
    std::vector<SortKey> keys;
  };
  // Steps 1-5 on b. `step` names the step in the rebalance log line. arrivals: appended where
  // their sort key is owned (may be null). during_exchange (may be empty): work on
  // Pieces::kInterior that runs while the ghost records are in flight, after sortOwned, when
  // the domain overlaps; returns whether it ran (then what is left is Pieces::kBorderRest).
  bool redistribute(Backend& b, double rebalance_threshold, long long step,
                    const Arrivals* arrivals = nullptr,
                    const std::function<void()>& during_exchange = {});
  // The particle count may change (emitters, outflow): the staged path on one rank too.
  void setOpen(bool open) { m_open = open; }
  bool open() const { return m_open; }
  // Fluid particles this rank dropped for leaving the domain (domain.outflow), since the start.
  std::uint64_t removedLocal() const { return m_removed; }
  // Ghost refresh of f after a pass (no-op on one rank). With `rest`, the pass ran over
  // Pieces::kExporting only, and rest() runs the other pieces while the messages are in flight.
  void refresh(Backend& b, HaloField f, const std::function<void()>& rest = {});
  // Whether passes are split around their refresh (distributed and distribution.overlap).
  bool overlap() const { return distributed() && m_overlap; }
  void setOverlap(bool on) { m_overlap = on; }

  // max/mean load - 1 over the ranks of b's owned particles (collective; 0 on one rank).
  double loadImbalance(const Backend& b) const {
    return distributed() ? m_decomp->imbalance(load(b.ownedCount())) : 0.0;
  }

  // Collectives (identity on one rank).
  void maxAll(float* v, int n) const;
  double maxAll(double v) const;
  long long sumAll(long long v) const;
  // Lowest rank with flagged == true, or size() when none.
  int firstFlagged(bool flagged) const;

  // What the exchanges moved: particles and MPI bytes by part, wall seconds by part.
  struct Stats {
    std::uint64_t migrants = 0, ghosts = 0, steps = 0, rebalances = 0;
    std::uint64_t mpi_migrants = 0, mpi_ghosts = 0, mpi_refresh = 0, mpi_control = 0;
    double t_migrate = 0, t_halo = 0, t_sort = 0, t_refresh = 0;  // t_refresh: not rest()
    // Pieces after the sort, and the interior ones among them (Pieces::kInterior), summed over
    // the steps; t_halo includes the work of during_exchange.
    std::uint64_t pieces = 0, interior_pieces = 0;
    std::uint64_t messages = 0;  // point-to-point messages this rank sent (plans)
  };
  Stats stats() const {
    Stats s = m_stats;
    s.messages = m_comm_stats.messages;
    return s;
  }
  std::size_t numGhosts() const { return m_num_ghosts; }

 private:
  void migrate(Backend& b, std::size_t num_migrants);
  bool buildHalo(Backend& b, const std::function<void()>& during_exchange);
  ParticleRecord* inbox(Backend& b, std::size_t n);

  MPI_Comm m_comm = MPI_COMM_NULL;
  int m_rank = 0, m_size = 1;
  std::unique_ptr<Decomposition> m_decomp;
  CommStats m_comm_stats;
  CommPlan m_fluid_plan, m_wall_plan;
  std::vector<ParticleRecord> m_send, m_recv;
  std::vector<std::uint32_t> m_refresh;
  std::size_t m_num_ghosts = 0;
  bool m_overlap = true;
  bool m_open = false;
  std::uint64_t m_removed = 0;
  void appendArrivals(Backend& b, const Arrivals* arrivals);
  std::uint32_t m_fluid_weight = 1000, m_wall_weight = 100;
  std::size_t m_owned_walls = 0;  // wall particles among the owned (walls migrate only on a rebalance)
  std::vector<std::uint32_t> weights(const std::vector<std::uint8_t>& wall) const;
  std::uint64_t load(std::size_t owned) const {
    return std::uint64_t(owned - m_owned_walls) * m_fluid_weight +
           std::uint64_t(m_owned_walls) * m_wall_weight;
  }
  Stats m_stats;
};

}  // namespace sph
