// Run diagnostics from a host snapshot of the particles: the quantities that show the known SPH
// failures (impact compression, particles behind walls, particle clumping, energy blow-up).
// `sph run` computes them at the start and the end of a run, prints a summary and writes
// OUTDIR/diagnostics.json, which the hard-case tests assert on.
#pragma once

#include <cstddef>
#include <limits>
#include <string>

#include "core/particle_store.h"
#include "core/scene_config.h"

namespace sph {

struct Diagnostics {
  long long step = 0;
  double time = 0;
  std::size_t fluid = 0, boundary = 0;
  std::size_t non_finite = 0;        // fluid particles with a NaN/Inf position, velocity or density
  // Compression: max over fluid of rho / rho0 - 1 (free-surface particles, short of neighbours,
  // read low densities; they are the min_density_ratio, not an error of the solver).
  double max_density_error = 0;
  double mean_density_error = 0;     // mean over fluid of |rho / rho0 - 1|
  double min_density_ratio = 0;      // min over fluid of rho / rho0
  // Fluid particles behind a wall: beyond the container's inner faces (the lid only when the
  // top is closed) or inside an obstacle box. Must be 0.
  std::size_t outside_walls = 0;
  std::size_t outside_domain = 0;    // fluid particles outside domain.min/max
  double min_pair_distance = 0;      // min distance of a fluid particle to any other particle,
                                     // relative to particles.spacing (capped at the support 2h)
  std::size_t isolated = 0;          // fluid particles with fewer than 12 other particles
                                     // within 2h: droplets of a few particles
  double max_speed = 0;              // max over fluid of |v| (m/s)
  double kinetic = 0;                // sum over fluid 1/2 m |v|^2 (J)
  double potential = 0;              // sum over fluid -m g . (x - domain.min) (J)
  // Open scenes (emitters, domain.outflow): particles emitted and fluid removed since the run's
  // step 0 (set by the caller; -1 in closed scenes, which leave them out of the JSON).
  long long emitted = -1, removed = -1;
  double energy() const { return kinetic + potential; }
};

// h: smoothing length (m). Boundary particles count as neighbours for the pair distance.
Diagnostics computeDiagnostics(const ParticleStore& s, const SceneConfig& cfg, double h,
                               long long step, double time);

// Relative drift of the total energy from `start` to `end`: (E_end - E_start) / E_start
// (0 when E_start is 0).
double energyDrift(const Diagnostics& start, const Diagnostics& end);

// Multi-line human-readable summary of the end state against the start.
std::string diagnosticsSummary(const Diagnostics& start, const Diagnostics& end);

// JSON document: {"outcome": ..., "message": ..., "start": {...}, "end": {...},
// "energy_drift": ..., "energy_drift_run": ...}. outcome: "completed", "stopped" (signal / wall
// limit, restartable) or "numerical_error" (the guard's message, naming step and particle, in
// "message"). "start" is this invocation's start (a restart's checkpoint state);
// energy_drift_run is the drift from the run's step 0 (null where unknown).
std::string diagnosticsJson(const Diagnostics& start, const Diagnostics& end,
                            const std::string& outcome, const std::string& message,
                            double run_drift = std::numeric_limits<double>::quiet_NaN());

// Writes diagnosticsJson to path atomically (temporary + rename).
void writeDiagnosticsFile(const std::string& path, const Diagnostics& start,
                          const Diagnostics& end, const std::string& outcome,
                          const std::string& message,
                          double run_drift = std::numeric_limits<double>::quiet_NaN());

}  // namespace sph
