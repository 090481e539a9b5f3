// The one interface between solvers and the compute backends (CPU reference, CUDA).
// Stage order of a WCSPH step (paper Figure 4), as the solver calls it:
//   buildNeighbours: 1 keys, 2 sort (key, index) and permute every array, 3 block list
//   computeDensity:  4 density and pressure (Tait) over the 27 neighbour blocks (the density by
//                    summation, or advanced by the continuity equation: setDensityStep)
//   computeForces:   5 pressure + viscosity + gravity accelerations; max |v|, max |a|
//   integrate(dt):   6 symplectic Euler (v += a dt, x += v dt), guards, new keys
// After buildNeighbours the particles are held in key order (ties by id); download() returns
// that order.
// Under MPI (src/dist/domain.h gives the step order) the backend also holds ghost particles
// (kind has kGhostFlag): neighbours only, never updated. The distribution stages below run on
// the backend's own memory (the device for CUDA): owners, migrant packing, halo selection and
// packing, the sort of owned + ghosts, and the ghost refreshes between the density passes
// (computeFluidDensity, computeWallPressure). Only packed records and refresh words reach the
// host, in buffers the backend owns (pinned for CUDA) and reuses.
// PCISPH (Solenthaler & Pajarola 2009; solver.method = "pcisph") replaces computeForces by:
//   predict(0) + predictedDensity (rho(t), pressure kept), computeNonPressureForces (gravity + viscosity at x(t)), then per
//   iteration predict(dt) -> predictedDensity (rho* at x*, pressure correction) ->
//   computeWallPressure -> pressureForces (accelerations = non-pressure + pressure); then
//   integrate(dt) as for WCSPH. The neighbour blocks of the step are not rebuilt in the loop.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "backend/probe_query.h"
#include "core/particle_store.h"
#include "params.cuh"
#include "particle_record.cuh"
#include "pcisph.cuh"

namespace sph {

// Host copy of the neighbour structure, for tests and diagnostics.
struct BlockList {
  std::vector<uint32_t> keys;         // particle keys in sorted order
  std::vector<uint32_t> block_keys;   // occupied blocks, ascending
  std::vector<uint32_t> block_start;  // size num_blocks + 1; block b = [start[b], start[b+1])
  std::vector<uint32_t> piece_start;  // B': pieces of at most N particles
  std::vector<uint32_t> piece_count;
  std::vector<uint32_t> piece_block;  // index of the block a piece belongs to
};

struct StepStatus {
  uint32_t flags = 0;           // StatusBits
  uint32_t particle_index = 0;  // lowest sorted index that tripped a flag
  uint32_t particle_id = 0;
  float value = 0.0f;           // the offending value (density, coordinate, ...)
  float max_speed = 0.0f;       // m/s, fluid particles
  float max_accel = 0.0f;       // m/s^2, fluid particles
};

struct NeighbourStats {
  double mean_neighbours = 0;   // fluid particles: neighbours within R (self excluded)
  double mean_candidates = 0;   // particles in the 27 blocks (the paper's candidates)
  double mean_staged = 0;       // of those, the ones a pair pass tests (CUDA: within R of the
                                // piece's box, BackendOptions::prune_candidates; CPU: all)
};

struct BackendOptions {
  int max_block_particles = 64;  // N
  int threads_per_particle = 2;  // CUDA: threads sharing one particle's sums (1, 2, 4, 8)
  // CUDA: the pair passes stage only the candidates within R of their piece's box (the 27
  // blocks' others cannot be a neighbour of any particle of the piece); false stages every
  // particle of the 27 blocks, as the paper does. The sums are bitwise the same either way.
  bool prune_candidates = true;
  bool gpu_debug = false;        // synchronise and check after every launch
  bool stage_timing = false;     // accumulate per-stage times (bench)
  int device = 0;
};

// The pieces a neighbour pass covers. Under MPI a pass whose results other ranks wait for is run
// in two launches around the ghost refresh (src/dist/domain.h): the pieces that hold exports
// first, so that their values can be sent while the rest are computed.
//   kExporting  pieces holding an export (after the compacting sort; none on one rank)
//   kRest       the others
//   kInterior   pieces whose 27 neighbour blocks all lie in this rank's key range: no ghost can
//               reach them, so their sums do not wait for the ghosts. Between sortOwned and
//               appendGhosts (the ghost records in flight) they are the owned particles' pieces
//               in the owned-only order, which the merge then carries over; after the sort the
//               same particles' pieces. None on one rank.
//   kBorderRest kRest without the interior pieces: what is left of a pass after its kInterior
//               part ran during the exchange (the summed fluid density, Simulation).
// kExporting, kBorderRest and kInterior are disjoint (an exported particle's block touches the
// peer's) and cover every piece.
enum class Pieces { kAll, kExporting, kRest, kInterior, kBorderRest };

// What a ghost refresh moves: (rho, p) of the fluid or of the wall ghosts, the PCISPH
// predicted positions (x*, mass) of the fluid ghosts, or the positions (x, mass) of the fluid
// ghosts (after integrate they still hold the start of the step's; the renderer's surface
// extraction reads the state after the step: Simulation::refreshGhostPositions).
enum class HaloField { kFluidRhoP, kWallRhoP, kFluidPredicted, kFluidPosition };
// 4-byte words per particle of a refresh.
inline int haloFieldWords(HaloField f) {
  return f == HaloField::kFluidPredicted || f == HaloField::kFluidPosition ? 4 : 2;
}

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;

  virtual void setParams(const PhysicsParams& phys, const SurfaceParams& surf) = 0;
  virtual void upload(const ParticleStore& s) = 0;
  virtual void download(ParticleStore& s) = 0;
  virtual std::size_t size() const = 0;

  virtual void buildNeighbours() = 0;
  // Both density passes over every piece (no refresh between them: one rank).
  void computeDensity() {
    computeFluidDensity(Pieces::kAll);
    computeWallPressure(Pieces::kAll);
  }
  virtual StepStatus computeForces() = 0;
  // The two passes of computeDensity(): fluid density + Tait pressure, then the wall pressure of
  // boundary particles from their fluid neighbours (a ghost refresh runs between them under MPI).
  // `part` selects the pieces (kExporting / kRest split the pass at the export list of the last
  // sortParticles; they cover every piece once between them, and results do not depend on it).
  virtual void computeFluidDensity(Pieces part) = 0;
  virtual void computeWallPressure(Pieces part) = 0;
  // sph.density = "continuity" (kernels/density_rate.cuh): the time step by which the next
  // computeFluidDensity advances the fluid density, rho += dt drho/dt(x, v, rho) at the state the
  // last integrate left: the last step's dt, 0 before the first step (the density is kept). The
  // split passes (kExporting, kRest) read the neighbours' densities of before the first of them.
  void setDensityStep(float dt) { m_density_dt = dt; }

  // ---- distribution stages (src/dist/domain.h runs them, in this order, every step) ---------
  // split: the P + 1 sort-key splitters (dist/decomposition.h); me: this rank.
  // 1. Keys of the owned particles at their positions and their owner ranks; the ghosts of the
  //    last step are dropped, and so (domain.outflow = "remove", PhysicsParams::outflow_remove)
  //    are fluid particles outside the domain: neither owned nor migrants, they leave the run
  //    with the compacting sort. Returns the number of migrants (owned here, owner elsewhere).
  virtual std::size_t assignOwners(const std::vector<uint64_t>& split, int me) = 0;
  //    Fluid particles the last assignOwners dropped for leaving the domain.
  virtual std::size_t removedCount() const = 0;
  // 2. The migrants as records (aux = destination rank), in index order; they leave this rank.
  //    The pointer is valid until the next stage call.
  virtual const ParticleRecord* packMigrants() = 0;
  // 3. Appends records as owned particles (migrants received).
  virtual void appendOwned(const ParticleRecord* r, std::size_t n) = 0;
  //    Sort keys (key, id) of the owned particles and whether each is a wall particle (after
  //    appendOwned; for a rebalance only).
  virtual void ownedSortKeys(std::vector<uint64_t>& out, std::vector<uint8_t>& wall) = 0;
  virtual std::size_t ownedCount() const = 0;
  // 4. Halo candidates: owned particles whose block has a neighbour block in another rank's
  //    range. Returns their number; *lo / *hi the lowest / highest such rank (-1 when none).
  virtual std::size_t haloCandidates(int* lo, int* hi) = 0;
  // 5. Sorted distinct block keys of the candidates whose blocks face rank `peer`.
  virtual void facingBlocks(int peer, std::vector<uint32_t>& blocks) = 0;
  // 6. Ghost exports to one peer, given the sorted blocks that peer occupies facing this rank:
  //    the candidates whose block touches one of them. Peers are given in ascending order; the
  //    fluid and wall exports are kept in two lists. Returns {fluid, wall} counts for this peer.
  //    clearExports() starts the lists of a step.
  virtual void clearExports() = 0;
  virtual std::pair<std::size_t, std::size_t> selectExports(const std::vector<uint32_t>& peer_blocks) = 0;
  // 7. Records of every export: the fluid list, then the wall list. Valid until the next stage.
  virtual const ParticleRecord* packExports() = 0;
  // 7a. Optional, after packExports, while the ghost records are exchanged: the owned particles
  //     are sorted now (CUDA: queued on the stream), with their block list, so that a pass over
  //     Pieces::kInterior can run before the ghosts arrive; sortParticles then sorts the ghosts
  //     alone and merges them in, in the same (key, id) order as sorting both. Without it (or on
  //     a backend that does nothing here: the CPU, which sorts the owned particles only when a
  //     kInterior pass asks) sortParticles sorts everything.
  virtual void sortOwned() {}
  // 8. Appends the ghosts received: n_fluid fluid records, then n_wall wall records.
  virtual void appendGhosts(const ParticleRecord* r, std::size_t n_fluid, std::size_t n_wall) = 0;
  //    Host buffers for n received records / `words` refresh words that appendOwned,
  //    appendGhosts and unpackRefresh read without a copy (pinned for CUDA), so that MPI
  //    receives straight into them; valid until the next stage call. nullptr: no such buffer.
  virtual ParticleRecord* recordInbox(std::size_t n) { (void)n; return nullptr; }
  virtual uint32_t* refreshInbox(std::size_t words) { (void)words; return nullptr; }
  // 9. Sort of owned + ghosts by (key, id) and the block list (as buildNeighbours); the export
  //    and ghost lists follow the particles to their sorted indices.
  virtual void sortParticles() = 0;
  // 10. Ghost refresh: the words of `f` of the exports of its kind, in export order, and their
  //     import into the ghosts of that kind. The words are in the returned buffer once
  //     refreshPacked() has returned (CUDA copies them on a second stream while the kernels
  //     queued after packRefresh run); valid until the next stage call. unpackRefresh may
  //     return before the ghosts are written: the backend's next pass waits for them.
  virtual const uint32_t* packRefresh(HaloField f, std::size_t* words) = 0;
  virtual void refreshPacked() {}
  //     Whether packRefresh returns before its words are ready (then the sends wait for
  //     refreshPacked(); otherwise they can leave before the rest of the pass runs).
  virtual bool packsAsync() const { return false; }
  //     Whether the passes run on a device while the calling thread goes on (CUDA: queued on a
  //     stream), so that work queued before an MPI wait costs the host nothing; the CPU
  //     backend's calling thread computes them itself.
  virtual bool passesBesideHost() const { return false; }
  virtual void unpackRefresh(HaloField f, const uint32_t* in, std::size_t words) = 0;
  //     Called now and then by the calling thread while a pass runs (the CPU backend: OpenMP
  //     thread 0, every few pieces) or while the host waits for the device (CUDA: between polls
  //     of the stream where it reads counts back), so that messages in flight progress without
  //     an MPI progress thread; empty to stop.
  virtual void setPassProgress(std::function<void()> f) { (void)f; }
  //     Pieces holding exports after the last sortParticles (0 on one rank), for the stats.
  virtual std::size_t exportingPieces() const { return 0; }
  //     Interior pieces (Pieces::kInterior) after the last sortParticles (0 on one rank), and
  //     all pieces.
  virtual std::size_t interiorPieces() const { return 0; }
  virtual std::size_t numPieces() const = 0;
  //     Times the host has waited for the device so far (CUDA: stream synchronisations and the
  //     polled waits; 0 for the CPU backend), for the exchange's latency model.
  virtual std::uint64_t hostSyncs() const { return 0; }
  // Host <-> device bytes moved (CUDA; 0 for the CPU backend) by part: "migrants", "ghosts",
  // "refresh", "control" (counts and block lists), "state" (upload/download of everything),
  // "probes" (sampleProbes: the query once, then per sample its words and terms).
  virtual std::map<std::string, std::uint64_t> transferBytes() const { return {}; }

  virtual StepStatus integrate(float dt) = 0;

  // ---- PCISPH stages (kernels/pcisph.cuh); a backend without them throws ------------------
  // Allocates (true) or frees (false) the predicted positions and non-pressure accelerations;
  // call before upload(). The other stages require it.
  virtual void setPredictorEnabled(bool on) {
    if (on) throw std::logic_error(name() + " backend: PCISPH is not supported");
  }
  // Fluid accelerations without pressure (gravity + viscosity) at the current positions and
  // densities; they are kept and also become the current accelerations. Max |v|, max |a|.
  virtual StepStatus computeNonPressureForces() { return unsupported("computeNonPressureForces"); }
  // x* = x + dt (v + dt a) with the wall collisions for fluid, x* = x for walls.
  virtual void predict(float) { unsupported("predict"); }
  // rho = rho* at x* (fluid), p = max(0, q.carry p + q.delta (rho* - rho0));
  // returns max over fluid of max(rho* - rho0, 0) / rho0.
  virtual float predictedDensity(const PcisphParams&) {
    unsupported("predictedDensity");
    return 0.0f;
  }
  // Accelerations = non-pressure + pressure (rest density, current p, start-of-step positions).
  virtual StepStatus pressureForces() { return unsupported("pressureForces"); }

  // Probes (src/solver/probes.h): one sample's pieces from this rank's owned fluid particles
  // (kind == kFluid exactly: ghosts and walls never count), evaluated where the particles live.
  // The CUDA backend runs one kernel over its particles and copies back only the sums, the
  // maxima and the point-probe terms (transferBytes()["probes"]); this default downloads the
  // whole state and runs the host reference. Every backend returns the same partial bit for bit
  // on the same particles (terms sorted by id; probe_query.h).
  virtual ProbePartial sampleProbes(const ProbeQuery& q) {
    ParticleStore s;
    download(s);
    return evaluateProbes(q, s);
  }

  // Sorted indices of fluid particles on the free surface (paper 4.1).
  virtual std::vector<uint32_t> surfaceParticles() = 0;

  // The renderer's device view of the surface (CUDA only): runs the same extraction as
  // surfaceParticles() but leaves the sorted indices on the device. The pointers are valid until
  // the next step or upload. Returns false for backends without device memory.
  struct DeviceSurface {
    const void* pos = nullptr;         // float4 (x, y, z, mass) by sorted index
    const void* vel = nullptr;         // float4 (vx, vy, vz, kind bits) by sorted index
    const uint32_t* indices = nullptr; // sorted indices of the surface particles
    std::size_t count = 0;             // number of surface particles
    std::size_t n = 0;                 // number of particles
    int device = -1;                   // CUDA device
    void* stream = nullptr;            // cudaStream_t the data was produced on
  };
  virtual bool deviceSurface(DeviceSurface& out) { return false; }

  virtual BlockList blockList() = 0;
  virtual NeighbourStats neighbourStats() = 0;

  // Bytes of memory held for the particles and neighbour structure (device memory for CUDA).
  virtual std::size_t memoryBytes() const = 0;
  // Accumulated milliseconds per stage since the last reset (when stage_timing is on).
  virtual std::map<std::string, double> stageTimesMs() const = 0;
  virtual void resetStageTimes() = 0;

 protected:
  float densityStep() const { return m_density_dt; }

 private:
  float m_density_dt = 0.0f;
  StepStatus unsupported(const char* what) const {
    throw std::logic_error(name() + " backend: " + what + " (PCISPH) is not supported");
  }
};

std::unique_ptr<Backend> makeCpuBackend(const BackendOptions& opt);
// Returns nullptr (and a reason) when the build has no CUDA or no device is usable.
std::unique_ptr<Backend> makeCudaBackend(const BackendOptions& opt, std::string* why_not);
// Number of usable CUDA devices (0 without CUDA support or without a device).
int cudaDeviceCount(std::string* why_not);
// "NVIDIA H100 80GB HBM3 (sm_90, 79.1 GiB, UUID ...)" for `sph info` and logs.
std::string cudaDeviceName(int device);
// Free memory of a CUDA device in bytes (cudaMemGetInfo; 0 when unknown), for the estimate's
// refusal before a run allocates anything.
std::size_t cudaFreeMemory(int device);

}  // namespace sph
