// What a run will cost before anything is allocated: exact particle counts from the scene's
// lattice (the same loops as buildScene, counted instead of pushed), host and device bytes per
// rank, the first time step and the steps to time.end, and a wall time from `sph bench --json`
// figures. `sph estimate` prints it; checkRunFits refuses a run that cannot fit, so `sph run`
// can call it before building the particles.
#pragma once

#include <cstdint>
#include <string>

#include "core/scene_config.h"

namespace sph::app {

// Fluid and wall (container + obstacle) particles exactly as buildScene(cfg) creates them.
// Throws ConfigError for the geometry errors buildScene throws (no fluid at this spacing,
// particles outside the domain, too many obstacles).
// emitted: the particles the [[emitter]]s add by time.end (exact from the nozzle lattice and the
// layer times; an upper bound on what the run holds, since domain.outflow may remove some).
struct ParticleCounts {
  uint64_t fluid = 0, wall = 0, emitted = 0;
  uint64_t total() const { return fluid + wall + emitted; }
};
ParticleCounts countParticles(const SceneConfig& cfg);

struct RunEstimate {
  ParticleCounts counts;
  int ranks = 1;
  uint64_t particles_per_rank = 0;  // the largest rank's owned particles (+ ghosts when ranks > 1)
  uint64_t ghosts_per_rank = 0;     // estimated halo of the largest rank (0 on one rank)
  // Bytes per rank. host: the process (base, measured) plus the particle arrays that a run holds
  // at its peak; device: the CUDA backend's buffers (0 for the CPU backend).
  uint64_t host_base_bytes = 0;      // the executable and its libraries (this process's VmRSS)
  uint64_t host_particle_bytes = 0;  // particle arrays at the peak
  uint64_t host_bytes() const { return host_base_bytes + host_particle_bytes; }
  uint64_t device_bytes = 0;
  bool cuda = false;
  double h = 0, c0 = 0, max_speed = 0;
  double first_dt = 0;          // s: the solver's rule at the initial velocity and gravity
  double dt_at_max_speed = 0;   // s: the same rule once the fluid moves at eos.max_speed
  uint64_t steps_min = 0, steps_max = 0;  // steps to time.end at those two time steps
};

// Host bytes per particle the one-rank driver holds at its peak, and those of the CUDA backend
// (104 B: every buffer doubled for ping-pong, see cuda_backend.cpp; +32 B for PCISPH).
double hostBytesPerParticle(const SceneConfig& cfg, bool cuda, int ranks);
double deviceBytesPerParticle(const SceneConfig& cfg);

// cuda: the run will use the CUDA backend (device memory counted, host staging too).
RunEstimate estimateRun(const SceneConfig& cfg, int ranks, bool cuda);

// What the machine offers; 0 = unknown (that check is skipped).
struct MemoryLimits {
  uint64_t host_available = 0;   // bytes for all ranks of this node
  int ranks_per_node = 1;        // ranks that share host_available
  uint64_t device_free = 0;      // bytes free on one device (each rank has its own)
};
// MemAvailable from /proc/meminfo, or the cgroup's limit when lower (a Slurm job's --mem).
uint64_t hostAvailableBytes();
// The resident set of this process (VmRSS), bytes: what the executable and libraries take.
uint64_t processResidentBytes();

// Throws ConfigError (exit 2 in the commands) naming the figures when the run exceeds the
// particle id range (32-bit ids; 2^31 - 1 per CUDA device for its sorted indices), the free
// host memory of the node, or the device's free memory.
void checkRunFits(const RunEstimate& e, const MemoryLimits& limits, const std::string& scene);

// Wall-time estimate from `sph bench --json FILE` records of the same backend and solver:
// particle-steps/s interpolated in log(particles) between the nearest records (clamped at the
// ends). Returns false (with *why) when the file has no usable record.
bool estimateWallSeconds(const std::string& bench_json, const RunEstimate& e,
                         const std::string& solver, double* seconds_min, double* seconds_max,
                         std::string* basis, std::string* why);

// The estimate as printed by `sph estimate` (and usable by `sph run --dry-run`).
std::string estimateText(const SceneConfig& cfg, const RunEstimate& e, const MemoryLimits& limits);

// `sph estimate` / `sph run --dry-run` in one call: prints the estimate of cfg (scene = its file,
// for messages) at `ranks` ranks, the wall time when bench_json is not empty, and returns the
// exit code: 0 fits, 2 would not fit or bad input (message logged). Allocates nothing.
int printEstimate(const SceneConfig& cfg, const std::string& scene, int ranks, int ranks_per_node,
                  bool cuda, double device_free_gib, const std::string& bench_json);

}  // namespace sph::app
