// Time stepping of one simulation spread over the ranks of an MPI communicator, each rank with
// its own backend (CPU: supportsGhosts()). The results do not depend on the rank count: every
// rank holds its owned particles plus ghosts in the global (key, id) order restricted to them,
// the sums run over the same neighbours in the same order, and dt is a global decision.
// Step order on every rank (all collective):
//   1 keys       Morton keys of the owned particles
//   2 migrate    particles whose (key, id) left this rank's range go to their owner
//                (rebalance first when max/mean load - 1 > distribution.rebalance_threshold)
//   3 sort       owned particles by (key, id)
//   4 halo       build the ghost plan, import ghosts (position, velocity, mass, id, kind)
//   5 upload     owned + ghosts merged in (key, id) order; backend.buildNeighbours keeps it
//   6 density    computeFluidDensity -> refresh fluid ghosts' rho, p
//                computeWallPressure -> refresh boundary ghosts' rho, p
//   7 forces     computeForces; all-reduce(MAX) of max |v| and max |a| -> dt (CFL)
//   8 integrate  owned fluid only; guards all-reduced (the lowest flagged rank's message)
//   9 download   the owned particles come back for the next step's keys
#pragma once

#include <mpi.h>

#include <functional>
#include <memory>
#include <string>

#include "backend/backend.h"
#include "core/scene.h"
#include "dist/comm_plan.h"
#include "dist/decomposition.h"
#include "dist/halo.h"
#include "dist/migration.h"
#include "solver/solver.h"

namespace sph {

class DistributedSimulation {
 public:
  // `scene` must be the same on every rank (built deterministically from the same config);
  // each rank keeps its share of it.
  // The simulation communicates on a duplicate of `comm` (errors returned to MPI_CHECK).
  DistributedSimulation(MPI_Comm comm, Scene scene, std::unique_ptr<Backend> backend);
  ~DistributedSimulation();
  DistributedSimulation(const DistributedSimulation&) = delete;
  DistributedSimulation& operator=(const DistributedSimulation&) = delete;

  // Restart: replaces the scene's particles by a saved global state (every rank passes the same
  // particles, in any order, masses included, e.g. a checkpoint written at any rank count) at the
  // given time and step. Call before initialise(), which then skips the boundary masses. The
  // continuation is bitwise the uninterrupted run's: the step depends on (key, id) order only.
  void restore(ParticleStore particles, double time, long long step, double last_dt = 0);
  // Boundary masses (whole scene, identically on every rank; not after restore()), initial split
  // and balance, then the first neighbour/density/force passes. Collective.
  void initialise();
  // One full step. Collective. Throws SimulationError on every rank when a guard trips on any.
  void step();
  // Steps 1-7 of the next step now (step() then goes straight to the time step): owned() and
  // ghosts() are then the state the halo was built from. Collective; for tests.
  void prepareStep();

  double time() const { return m_time; }
  long long stepCount() const { return m_step; }
  double lastDt() const { return m_dt; }
  const StepStatus& lastStatus() const { return m_status; }
  const Scene& scene() const { return m_scene; }
  Backend& backend() { return *m_backend; }

  // This rank's owned particles (no ghosts), ordered by (key, id) as of the last sort.
  const ParticleStore& owned() const { return m_owned; }
  // Collective: every rank's owned particles on `root` (concatenated by rank), empty elsewhere.
  ParticleStore gather(int root = 0) const;
  std::size_t globalCount() const;  // collective

  const Decomposition& decomposition() const { return m_decomp; }
  const Halo& halo() const { return m_halo; }
  std::size_t numGhosts() const { return m_halo.numGhosts(); }
  // Ghost particles as last imported (kind with kGhostFlag), for tests.
  const ParticleStore& ghosts() const { return m_ghosts; }
  // Halo: build, ghost import and refreshes. Comm: migration, balance and reductions.
  const CommStats& haloStats() const { return m_halo_stats; }
  const CommStats& commStats() const { return m_comm_stats; }
  std::size_t migratedParticles() const { return m_migrated; }
  // Wall seconds of this rank by part of the step (prepare + step, cumulative): `device` the
  // backend passes (neighbours, density, forces, integrate), `transfer` uploads, downloads and
  // halo field reads/writes (host <-> device for CUDA), `total` everything. Host work (keys,
  // sorts, merges, plans) is total - device - transfer - halo - comm seconds.
  struct PhaseTimes {
    double device = 0, transfer = 0, total = 0;
  };
  const PhaseTimes& phaseTimes() const { return m_phase; }
  MPI_Comm comm() const { return m_comm; }

 private:
  void prepare();  // steps 1-7
  void migrate(std::vector<uint32_t>& keys);
  void refresh(const CommPlan& plan, const std::vector<uint32_t>& export_local,
               const std::vector<uint32_t>& import_local);
  void downloadOwned();

  MPI_Comm m_comm;
  int m_rank = 0, m_size = 1;
  Scene m_scene;
  std::unique_ptr<Backend> m_backend;
  CommStats m_halo_stats, m_comm_stats;
  Decomposition m_decomp;
  Migration m_migration;
  Halo m_halo;
  MortonTables m_tables;
  ParticleStore m_owned, m_ghosts;
  // Sub-plans of the halo for the refreshes, and the merged (backend) indices of their exports
  // and imports.
  CommPlan m_fluid_plan, m_wall_plan;
  std::vector<uint32_t> m_fluid_export, m_fluid_import, m_wall_export, m_wall_import;
  StepStatus m_status;
  double m_time = 0, m_dt = 0;
  long long m_step = 0;
  std::size_t m_migrated = 0;
  PhaseTimes m_phase;
  bool m_initialised = false;
  bool m_restored = false;
  bool m_forces_ready = false;
};

// "rank 0 -> host -> cpu: 1234 particles (1000 fluid)" for every rank, gathered on rank 0
// (one line per rank, empty string elsewhere). Collective.
std::string rankMap(MPI_Comm comm, const std::string& device, std::size_t particles,
                    std::size_t fluid);

// Runs body(); an exception escaping it on any rank is printed with that rank and ends every
// rank of the job with MPI_Abort (exit code 1), so one failing rank never leaves the others
// hanging in a collective.
int runOrAbort(MPI_Comm comm, const std::function<int()>& body);

}  // namespace sph
