// The one interface between solvers and the compute backends (CPU reference, CUDA).
// Stage order of a WCSPH step (paper Figure 4), as the solver calls it:
//   buildNeighbours: 1 keys, 2 sort (key, index) and permute every array, 3 block list
//   computeDensity:  4 density and pressure (Tait) over the 27 neighbour blocks
//   computeForces:   5 pressure + viscosity + gravity accelerations; max |v|, max |a|
//   integrate(dt):   6 symplectic Euler (v += a dt, x += v dt), guards, new keys
// After buildNeighbours the particles are held in key order (ties by id); download() returns
// that order.
// Under MPI (src/solver/distributed.h) the store also holds ghost particles (kind has
// kGhostFlag): neighbours only, never updated. computeDensity() is then run as its two passes,
// computeFluidDensity() and computeWallPressure(), with a halo refresh of the ghosts' density
// and pressure (readField/writeField) after each.
// PCISPH (Solenthaler & Pajarola 2009; solver.method = "pcisph") replaces computeForces by:
//   predict(0) + predictedDensity (rho(t), pressure kept), computeNonPressureForces (gravity + viscosity at x(t)), then per
//   iteration predict(dt) -> predictedDensity (rho* at x*, pressure correction) ->
//   computeWallPressure -> pressureForces (accelerations = non-pressure + pressure); then
//   integrate(dt) as for WCSPH. The neighbour blocks of the step are not rebuilt in the loop.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/particle_store.h"
#include "params.cuh"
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
  double mean_candidates = 0;   // particles examined in the 27 blocks
};

struct BackendOptions {
  int max_block_particles = 64;  // N
  int threads_per_particle = 2;  // CUDA: threads sharing one particle's sums (1, 2, 4, 8)
  bool gpu_debug = false;        // synchronise and check after every launch
  bool stage_timing = false;     // accumulate per-stage times (bench)
  int device = 0;
};

// Per-particle scalar arrays a backend can read and write by sorted index (halo refresh).
enum class ScalarField { kX, kY, kZ, kVx, kVy, kVz, kDensity, kPressure, kMass };

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;

  virtual void setParams(const PhysicsParams& phys, const SurfaceParams& surf) = 0;
  virtual void upload(const ParticleStore& s) = 0;
  virtual void download(ParticleStore& s) = 0;
  virtual std::size_t size() const = 0;

  virtual void buildNeighbours() = 0;
  virtual void computeDensity() = 0;
  virtual StepStatus computeForces() = 0;
  // The two passes of computeDensity(): fluid density + Tait pressure, then the wall pressure of
  // boundary particles from their fluid neighbours. Backends without the split run both in the
  // first and report supportsGhosts() == false (the distributed driver then refuses them).
  virtual void computeFluidDensity() { computeDensity(); }
  virtual void computeWallPressure() {}
  // Ghost particles (kGhostFlag) are honoured and readField/writeField work.
  virtual bool supportsGhosts() const { return false; }
  // out[k] = field[idx[k]] / field[idx[k]] = in[k], indices in the current (sorted) order.
  virtual void readField(ScalarField f, const std::vector<uint32_t>& idx, std::vector<float>& out) {
    throw std::logic_error(name() + " backend: readField is not supported (no MPI halo)");
  }
  virtual void writeField(ScalarField f, const std::vector<uint32_t>& idx,
                          const std::vector<float>& in) {
    throw std::logic_error(name() + " backend: writeField is not supported (no MPI halo)");
  }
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

  // Sorted indices of fluid particles on the free surface (paper 4.1).
  virtual std::vector<uint32_t> surfaceParticles() = 0;

  virtual BlockList blockList() = 0;
  virtual NeighbourStats neighbourStats() = 0;

  // Bytes of memory held for the particles and neighbour structure (device memory for CUDA).
  virtual std::size_t memoryBytes() const = 0;
  // Accumulated milliseconds per stage since the last reset (when stage_timing is on).
  virtual std::map<std::string, double> stageTimesMs() const = 0;
  virtual void resetStageTimes() = 0;

 private:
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

}  // namespace sph
