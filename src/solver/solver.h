// Time stepping of one simulation on one backend. The step order (paper Figure 4):
//   buildNeighbours -> computeDensity -> computeForces -> dt (CFL) -> integrate -> guards
// (with sph.density = "continuity" computeDensity advances rho by the previous step's dt, from
// the velocities and positions that step produced: kernels/density_rate.cuh)
// With solver.method = "pcisph" (Solenthaler & Pajarola 2009) the pressure comes from the
// predictive-corrective loop instead of the equation of state:
//   buildNeighbours -> density at x (predict(0), predictedDensity with delta = 0) ->
//   computeNonPressureForces -> dt (flow CFL) ->
//   repeat { predict -> predictedDensity -> computeWallPressure -> pressureForces } until the
//   largest compression is below solver.density_error (and at least solver.min_iterations, at
//   most solver.max_iterations) -> integrate -> guards
// Boundary particle masses psi_b = rho0 / sum_k W_bk (Akinci et al. 2012) are computed once at
// initialisation on the CPU backend.
// Open scenes (src/core/emitters.h, domain.outflow): each step's redistribute first takes out
// the fluid that left the domain (outflow = "remove") and brings in the layers the emitters are
// due (solver/emission.h); the global particle count is kept on every rank.
// The same Simulation runs on 1..P MPI ranks: every step starts with the domain's redistribute
// (src/dist/domain.h: owners, migration, halo, sort; on one rank just the sort and block list),
// ghost refreshes follow each pass that changes what neighbours read (rho and p after the
// density passes; x* after each PCISPH predict, then rho and p), and every decision (dt, the
// PCISPH iteration count and retries, the guards) is taken from all-reduced values, so the
// result is bitwise the same at every rank count.
#pragma once

#include <mpi.h>

#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

#include "backend/backend.h"
#include "core/scene.h"
#include "dist/domain.h"
#include "solver/emission.h"

namespace sph {

// Numerical trouble found by the guards: names the step, the particle id and the value.
class SimulationError : public std::runtime_error {
 public:
  SimulationError(const std::string& msg, long long step, uint32_t particle_id)
      : std::runtime_error(msg), m_step(step), m_id(particle_id) {}
  long long step() const { return m_step; }
  uint32_t particleId() const { return m_id; }

 private:
  long long m_step;
  uint32_t m_id;
};

// Sets psi_b for the boundary particles that have no mass yet (Akinci volumes, thin walls).
void computeBoundaryMasses(ParticleStore& s, const PhysicsParams& phys, double rest_density);

// Adaptive time step: CFL on the speed of sound plus flow speed, and the force criterion.
double cflTimeStep(const PhysicsParams& P, double cfl, double dt_max, float max_speed,
                   float max_accel);
// PCISPH: not bound by the speed of sound; CFL on the flow speed, dt <= cfl h / max |v|, and
// the force criterion dt <= 0.25 sqrt(h / max |a|) on the non-pressure accelerations.
double pcisphTimeStep(const PhysicsParams& P, double cfl, double dt_max, float max_speed,
                      float max_accel);

// PCISPH adaptive time step (solver.adaptive_dt; after Ihmsen et al. 2010, "Boundary handling
// and adaptive time-stepping for PCISPH"): a step whose solve reaches solver.max_iterations above
// solver.density_error is taken again with dt times 0.9 sqrt(target / error), kept within
// [0.3, 0.8]; the next step's dt may then grow by 2% after a solve within a quarter of the cap
// (or within solver.min_iterations), and eases off by 10% after one above half of it. dt never
// goes below the weakly compressible step time.cfl h / (c0 + max |v|) (cflTimeStep).
constexpr double kPcisphRetryShrinkMin = 0.3, kPcisphRetryShrinkMax = 0.8;
constexpr double kPcisphDtGrowth = 1.02, kPcisphDtEase = 0.9;
// A PCISPH step that ends with a compression above max(10 solver.density_error, 5%) stops the
// run (SimulationError): the solve has diverged.
constexpr double kPcisphDivergedFactor = 10.0, kPcisphDivergedMin = 0.05;

// PCISPH iteration counts and density errors (all zero for WCSPH).
struct PcisphStats {
  int last_iterations = 0;          // iterations of the last step
  float last_density_error = 0;     // max relative compression reached in the last step
  float max_density_error = 0;      // the largest last_density_error so far
  int max_iterations_used = 0;      // the most iterations any step took
  long long steps = 0;              // PCISPH steps taken
  long long iterations = 0;         // iterations over all steps
  long long cap_hits = 0;           // steps that ended above the target (cap reached, and with
                                    // solver.adaptive_dt the time step at its floor)
  long long retries = 0;            // solver.adaptive_dt: steps taken again with a smaller dt
  double min_dt = 0;                // the smallest time step taken (s)
  long long rising_iterations = 0;  // iterations whose error exceeded the previous iteration's
                                    // in the same solve (an over-relaxed solve oscillates)
  double meanIterations() const { return steps ? double(iterations) / double(steps) : 0.0; }
};

class Simulation {
 public:
  // One rank, no MPI (tests and tools that never call MPI_Init).
  Simulation(Scene scene, std::unique_ptr<Backend> backend, int max_block_particles = 64);
  // Spread over the ranks of comm (MPI_COMM_NULL = one rank without MPI). `scene` must be the
  // same on every rank; each rank keeps its share of the particles.
  Simulation(MPI_Comm comm, Scene scene, std::unique_ptr<Backend> backend);
  ~Simulation();

  // Restart: replaces the scene's initial particles by a saved state (e.g. a CheckpointState's
  // particles, in any order, masses included; under MPI every rank passes the same global state)
  // at the given time and step count. Call before initialise(), which then uses these particles
  // as they are (no boundary masses computed).
  // dt_limit: the PCISPH adaptive time-step limit of the saved run (dtLimit(); 0 = none).
  // emitters: the emitter state of the saved run (nullptr: nothing emitted yet, the scene's
  // initial state); removed: fluid particles the saved run had removed (domain.outflow).
  void restore(ParticleStore particles, double time, long long step, double last_dt = 0,
               double dt_limit = 0, const EmitterState* emitters = nullptr,
               std::uint64_t removed = 0);

  // Boundary masses (not after restore()), the initial split over the ranks, upload, and the
  // first neighbour/density/force passes. Collective.
  void initialise();
  // One full step. Collective. Throws SimulationError (on every rank) when a guard trips on any
  // rank (the state is kept, so the caller can still write it out).
  void step();
  // The passes of the next step before dt (redistribute, density, forces) now: step() then goes
  // straight to the time step. For tests that look at the halo of a state. Collective.
  void prepareStep();

  double time() const { return m_time; }
  long long stepCount() const { return m_step; }
  double lastDt() const { return m_dt; }
  // PCISPH with solver.adaptive_dt: the limit on the next step's dt (0 = none); part of the
  // restart state.
  double dtLimit() const { return m_dt_limit; }
  const StepStatus& lastStatus() const { return m_status; }
  bool pcisph() const { return m_pcisph; }
  // Whether the last step's interior pieces computed their fluid density while the ghost
  // records were exchanged (Domain::redistribute; WCSPH with the summed density, overlap on).
  bool interiorDuringExchange() const { return m_interior_early; }
  const PcisphStats& pcisphStats() const { return m_pcisph_stats; }
  Backend& backend() { return *m_backend; }
  const Scene& scene() const { return m_scene; }
  Domain& domain() { return *m_domain; }
  const Domain& domain() const { return *m_domain; }
  int rank() const { return m_domain->rank(); }
  int ranks() const { return m_domain->size(); }

  // Collective: the fluid ghosts take their owners' current positions. After a step they still
  // hold those of the step's start (ghosts are never integrated); a pass over the state after
  // the step that reads neighbours (the renderer's surface extraction) then sees the same
  // neighbours as on one rank. The next step drops the ghosts anyway. No-op on one rank.
  void refreshGhostPositions();

  // This rank's owned particles (no ghosts) in sorted order, copied to the host.
  ParticleStore snapshot();
  // The snapshot and one free-surface flag per particle of it (1 = fluid on the free surface,
  // the renderer's extraction, Backend::surfaceParticles). Under MPI call
  // refreshGhostPositions() first, so that the surface does not break at rank boundaries.
  ParticleStore snapshotWithSurface(std::vector<std::uint8_t>& surface);
  // This rank's ghosts as last imported (kind with kGhostFlag), copied to the host. For tests.
  ParticleStore ghosts();
  // Collective: every rank's owned particles on `root` (concatenated by rank), empty elsewhere.
  // On one rank the snapshot.
  ParticleStore gather(int root = 0);
  std::size_t globalCount();  // collective: owned particles over all ranks
  // Particles of the run over all ranks (no collective: kept up to date by every step; it
  // changes only in open scenes), particles emitted and fluid removed so far (all ranks).
  std::uint64_t particleCount() const { return m_count; }
  const EmitterState& emitterState() const { return m_emit; }
  std::uint64_t emittedCount() const { return m_emit.emitted; }
  std::uint64_t removedCount() const { return m_removed; }

 private:
  void stepWcsph();
  void stepPcisph();
  void prepareForces();  // the passes before dt: redistribute, density, forces of the state
  void finishStep(const StepStatus& guards);  // advance time and step; throw on a guard
  StepStatus globalMotion(StepStatus st) const;  // max |v|, max |a| over the ranks
  // A density pass, then the ghost refresh of f (split around it when the domain overlaps).
  // rest: the pieces left for the refresh's flight, Pieces::kRest or (after an interior part ran
  // during the ghost exchange) Pieces::kBorderRest.
  void passThenRefresh(void (Backend::*pass)(Pieces), HaloField f, Pieces rest = Pieces::kRest);
  // Throws SimulationError when m_dt does not advance time (naming which bound set it).
  void checkDt(double acoustic, double flow) const;

  Scene m_scene;
  std::unique_ptr<Backend> m_backend;
  std::unique_ptr<Domain> m_domain;
  StepStatus m_status;
  double m_time = 0, m_dt = 0;
  long long m_step = 0;
  bool m_initialised = false;
  bool m_restored = false;  // particles come from restore(): masses are already set
  bool m_forces_ready = false;  // forces of the current state computed (after initialise)
  bool m_interior_early = false;  // see interiorDuringExchange()
  bool m_pcisph = false;        // solver.method == "pcisph"
  double m_grad_square_sum = 0; // PCISPH: sum |grad W|^2 over the prototype lattice
  double m_dt_limit = 0;        // PCISPH adaptive dt: limit for the next step (0 = none yet)
  PcisphStats m_pcisph_stats;
  EmitterState m_emit;           // emitters: layers emitted, next id (checkpointed)
  bool m_emit_restored = false;
  std::uint64_t m_removed = 0;   // fluid removed by domain.outflow = "remove", all ranks
  std::uint64_t m_count = 0;     // particles over all ranks
  MortonTables m_tables;         // keys of the emitted particles (their owner rank)
};

// "rank 0 -> host -> cpu: 1234 particles (1000 fluid)" for every rank, gathered on rank 0
// (one line per rank, empty string elsewhere). Collective.
std::string rankMap(MPI_Comm comm, const std::string& device, std::size_t particles,
                    std::size_t fluid);

// Runs body(); an exception escaping it on any rank is printed with that rank and ends every
// rank of the job with MPI_Abort (exit code 1), so one failing rank never leaves the others
// hanging in a collective.
int runOrAbort(MPI_Comm comm, const std::function<int()>& body);

std::string describeStatus(const StepStatus& st, long long step, double time);

}  // namespace sph
