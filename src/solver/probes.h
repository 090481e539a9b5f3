// Scene-defined probes sampled into OUTDIR/probes.csv, one row per sample (every
// probes.interval_steps steps), so that any run can be compared with measurements. A sample is
// evaluated where the particles live (Backend::sampleProbes: on the GPU by one kernel over the
// particles, copying back only the sums, maxima and point-probe terms, not the particles).
//   [[probe]]  point value: Shepard-normalised SPH interpolation of the fluid particles within
//              the support radius 2h, q(x) = sum_j q_j W_j V_j / sum_j W_j V_j, V_j = m_j / rho_j.
//              Boundary particles never contribute, so a probe on a wall's inner face is a wall
//              pressure sensor reading the kernel-weighted fluid pressure next to the wall. With
//              no fluid in reach a probe reads p = 0 (gauge pressure of air), rho and v = nan.
//              With probe.diameter > 0 the sensor is a disc on that wall face (core/wall_sensor.h)
//              and reads the mean of the pressures at its sample points.
//   [[gauge]]  water height above z0 at (x, y). method = "fraction" (a wave probe): the fluid
//              fraction phi(z) = sum_j V_j W(x - x_j) on the vertical line through (x, y) is
//              sampled every dx/4 from z0 up to the domain's top; the level is where phi, going
//              up, first falls below 1/2 after it has reached 1/2 (linear between samples), so a
//              droplet or a thin sheet above the water, whose phi stays below 1/2, does not count;
//              0 when phi never reaches 1/2. method = "highest": the highest fluid particle within
//              a horizontal distance h of (x, y), plus dx/2 (its half spacing); 0 when dry.
//   [probes]   surge_front: max over fluid of d.(x - o) + dx/2 (only particles less than
//              front_max_height above o when that is set); density: max (rho - rho0) / rho0 and
//              mean |rho - rho0| / rho0 over the fluid.
//   open scenes ([[emitter]] or domain.outflow = "remove"), when any of the above is sampled:
//              "fluid [1]" (fluid particles in the run), "emitted [1]" and "removed [1]" (particles
//              emitted and fluid removed since step 0).
// Results do not depend on the backend, the particle order or how particles are spread over
// MPI ranks:
// the point sums run over contributions sorted by particle id, maxima are exact, and the mean
// deviation and the gauges' fluid fractions are summed in fixed point (kernels/probes.cuh).
#pragma once

#include <mpi.h>

#include <chrono>
#include <cstdint>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "backend/probe_query.h"
#include "core/particle_store.h"
#include "core/scene_config.h"
#include "params.cuh"

namespace sph {

class ProbeSet {
 public:
  ProbeSet(const SceneConfig& cfg, const PhysicsParams& phys);

  bool empty() const { return m_columns.empty(); }
  // Column names with units, e.g. "P1_p [Pa]", "front [m]".
  const std::vector<std::string>& columns() const { return m_columns; }

  // What a sample asks of the particles (Backend::sampleProbes).
  const ProbeQuery& query() const { return m_query; }
  // The pieces of the fluid particles of s (the host reference), or of the owned fluid
  // particles on a backend (where they live); the same bits either way.
  ProbePartial evaluateLocal(const ParticleStore& s) const { return evaluateProbes(m_query, s); }
  ProbePartial evaluateLocal(Backend& b) const { return b.sampleProbes(m_query); }
  // Values in column order from the (merged) pieces.
  std::vector<double> finish(ProbePartial all) const;
  // Collective: rank 0 gets every rank's pieces (terms gathered, maxima reduced); others
  // get an empty partial.
  ProbePartial reduce(MPI_Comm comm, const ProbePartial& local) const;

  std::vector<double> evaluate(const ParticleStore& s) const { return finish(evaluateLocal(s)); }
  std::vector<double> evaluate(Backend& b) const { return finish(evaluateLocal(b)); }

 private:
  double gaugeLevel(std::size_t g, const long long* phi) const;

  SceneConfig m_cfg;
  bool m_counts = false;  // open scene: the fluid / emitted / removed columns
  std::vector<std::string> m_columns;
  // Sample points per probe (ProbeGroup), the gauges' levels ("fraction": z_k = z_lo + k dz,
  // k < count, at fraction[first + k]; count 0 for "highest").
  ProbeQuery m_query;
};

// Writes probes.csv: a header naming each column with its unit, then
//   step, t [s], solver_wall [s], <probe columns>
// solver_wall is the wall-clock time since the first sample (step 0) minus the time spent sampling,
// i.e. what the run would have cost without probes.
class ProbeRecorder {
 public:
  // Opens OUTDIR/probes.csv when the scene has probes and `write` is set (rank 0 of a
  // distributed run); otherwise active() is false on every rank.
  // resume_after_step >= 0 (a restart): the existing file keeps its rows up to that step and
  // new rows are appended, solver_wall continuing from the last kept row.
  ProbeRecorder(const SceneConfig& cfg, const PhysicsParams& phys, const std::string& out_dir,
                bool write = true, long long resume_after_step = -1);
  ~ProbeRecorder();

  bool active() const { return !m_set.empty(); }
  // Due every interval_steps steps (step 0 included); `last` (the final state) is always due
  // unless that step was sampled already.
  bool due(long long step, bool last = false) const {
    return active() && step != m_last_step && (last || step % m_interval == 0);
  }
  // One rank: the sample from the particles on `backend` (Backend::sampleProbes).
  void sample(long long step, double time, Backend& backend, bool last = false);
  // Distributed: every rank calls it with its backend, whose owned particles it evaluates
  // (collective when due).
  void sampleDistributed(MPI_Comm comm, long long step, double time, Backend& backend,
                         bool last = false);
  void flush();
  // The run's emitted and removed counts for the next sample (open scenes).
  void setCounts(long long emitted, long long removed) { m_emitted = emitted, m_removed = removed; }
  double samplingSeconds() const { return m_probe_seconds; }
  std::string path() const { return m_path; }

 private:
  void writeRow(long long step, double time, double wall, const std::vector<double>& values);

  ProbeSet m_set;
  int m_interval = 1;
  std::string m_path;
  std::ofstream m_file;
  std::chrono::steady_clock::time_point m_t0;
  double m_probe_seconds = 0;
  long long m_last_step = -1;
  long long m_emitted = 0, m_removed = 0;
  bool m_started = false;
  std::chrono::steady_clock::time_point m_last_flush;
};

}  // namespace sph
