// sph run under mpirun with more than one rank: the distributed driver (solver/distributed.h).
// Every rank loads the scene and builds it identically; rank 0 prepares the output folder and
// writes every file (the ranks' particles are gathered to it, or written collectively with
// parallel HDF5), so the output is the same as a one-rank run's. Checkpoints are global (gathered
// on rank 0) and restart at any rank count; SIGTERM / SIGUSR1 / the wall limit stop all ranks in
// the same step. Any exception on one rank ends the whole job with that rank's message.
#include <mpi.h>
#if __has_include(<mpi-ext.h>)
#include <mpi-ext.h>  // Open MPI: MPIX_Query_cuda_support
#endif

#include <fmt/format.h>

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

#include "app/run_control.h"
#include "app/run_setup.h"
#include "core/build_info.h"
#include "core/config.h"
#include "core/log.h"
#include "core/mpi_check.h"
#include "io/hdf5_writer.h"
#include "solver/diagnostics.h"
#include "solver/distributed.h"
#include "solver/probes.h"

namespace sph::app {

namespace {

// Rank 0 runs f(); its ConfigError (if any) is shared so every rank returns the same way.
bool onRootShared(MPI_Comm comm, const std::function<void()>& f) {
  int rank = mpiRank(comm);
  char msg[1024] = {0};
  int ok = 1;
  if (rank == 0) {
    try {
      f();
    } catch (const ConfigError& e) {
      ok = 0;
      std::strncpy(msg, e.what(), sizeof msg - 1);
    }
  }
  MPI_CHECK(MPI_Bcast(&ok, 1, MPI_INT, 0, comm));
  if (!ok && rank == 0) logError(msg);
  return ok != 0;
}

// Open MPI's run-time answer to "can device pointers be passed?" (false where unknown).
bool mpiCudaAware() {
#if defined(MPIX_CUDA_AWARE_SUPPORT) && MPIX_CUDA_AWARE_SUPPORT
  return MPIX_Query_cuda_support() == 1;
#else
  return false;
#endif
}

int runDistributedImpl(const SceneConfig& cfg, const DistributedRunOptions& o) {
  MPI_Comm comm = MPI_COMM_WORLD;
  const int rank = mpiRank(comm), size = mpiSize(comm);
  if (rank != 0) setLogLevel(LogLevel::kQuiet);  // errors still print, with the rank
  Scene scene;
  try {
    scene = buildScene(cfg);
  } catch (const ConfigError& e) {
    if (rank == 0) logError(e.what());
    return 2;
  }
  const std::string resolved = resolvedSceneToml(cfg);
  const std::string ckpt_hash = restartSceneHash(cfg);
  const bool restart = !o.restart.empty();
  // Restart: every rank reads the same (global) checkpoint and verifies it; all must succeed
  // before anything is written. A checkpoint of any rank count fits: it holds every particle.
  CheckpointState ckpt;
  std::string ckpt_path;
  if (restart) {
    std::string error;
    int ok = loadRestartCheckpoint(o.out, o.restart, o.scene_path, ckpt_hash, &ckpt, &ckpt_path,
                                   &error)
                 ? 1
                 : 0;
    if (ok && ckpt.particles.size() != scene.particles.size()) {
      ok = 0;
      error = fmt::format("--restart: checkpoint '{}' holds {} particles, the scene {}", ckpt_path,
                          ckpt.particles.size(), scene.particles.size());
    }
    int all_ok = 0;
    MPI_CHECK(MPI_Allreduce(&ok, &all_ok, 1, MPI_INT, MPI_MIN, comm));
    if (!all_ok) {
      if (rank == 0)
        logError(error.empty() ? "--restart: the checkpoint could not be read on every rank" : error);
      return 2;
    }
  }
  if (!onRootShared(comm, [&] {
        if (restart) {
          if (access(o.out.c_str(), W_OK) != 0)
            throw ConfigError(fmt::format("output folder '{}' is not writable: {}", o.out,
                                          std::strerror(errno)));
        } else {
          prepareOutputDir(o.out, o.overwrite);
        }
        writeText(o.out + "/scene.toml", resolved);
      }))
    return 2;
  BackendOptions bopt;
  bopt.max_block_particles = cfg.max_block_particles;
  // One rank per GPU, chosen from the node-local rank (CUDA_VISIBLE_DEVICES is honoured by the
  // runtime); ranks beyond the GPU count share them round-robin.
  std::unique_ptr<Backend> backend;
  std::string why, device_name = "cpu";
  const int gpus = o.backend == "cpu" ? 0 : cudaDeviceCount(&why);
  if (gpus > 0) {
    MPI_Comm node;
    MPI_CHECK(MPI_Comm_split_type(comm, MPI_COMM_TYPE_SHARED, rank, MPI_INFO_NULL, &node));
    int local = 0;
    MPI_CHECK(MPI_Comm_rank(node, &local));
    MPI_CHECK(MPI_Comm_free(&node));
    bopt.device = local % gpus;
    backend = makeCudaBackend(bopt, &why);
    if (backend) device_name = fmt::format("GPU {} {}", bopt.device, cudaDeviceName(bopt.device));
  }
  int have_cuda = backend ? 1 : 0, all_cuda = 0;
  MPI_CHECK(MPI_Allreduce(&have_cuda, &all_cuda, 1, MPI_INT, MPI_MIN, comm));
  if (o.backend == "cuda" && !all_cuda) {
    if (rank == 0) logError(fmt::format("--backend cuda: no usable CUDA device on every rank ({})", why));
    return 2;
  }
  if (!all_cuda) {  // every rank runs the same backend
    backend = makeCpuBackend(bopt);
    device_name = "cpu";
  }
  const std::string device = backend->name();
  if (all_cuda && rank == 0)
    logInfo(fmt::format("MPI CUDA-aware: {}; halo and migration data go through host memory "
                        "(device pointers are not passed to MPI)",
                        mpiCudaAware() ? "yes" : "no"));

  const RunMetadata meta = runMetadata(cfg, resolved, fmt::format("{} x {} MPI ranks", device, size));
  const OutputFields fields = outputFields(cfg);
  logInfo(fmt::format("scene '{}' ({}): {} fluid + {} boundary particles, spacing {} m, h = {:.4g} "
                      "m, c0 = {:.4g} m/s, backend {} on {} MPI ranks; output to {}",
                      cfg.name, o.scene_path, scene.n_fluid, scene.n_boundary, cfg.spacing,
                      scene.phys.h, scene.phys.c0, device, size, o.out));

  // Parallel HDF5: every rank writes its own rows collectively; serial HDF5: rank 0 writes the
  // gathered particles. Either way one file per output step, ordered by id.
  const bool collective = OutputWriter::parallelAvailable();
  std::unique_ptr<OutputWriter> writer;
  if (rank == 0 || collective) writer = std::make_unique<OutputWriter>(o.out, meta, fields);
  ProbeRecorder probes(cfg, scene.phys, o.out, rank == 0, restart ? ckpt.step : -1);
  const double h = scene.phys.h;
  DistributedSimulation sim(comm, std::move(scene), std::move(backend));
  auto writeStep = [&](bool boundary) {
    std::string f;
    if (collective && !boundary)
      return writer->writeStepCollective(comm, sim.stepCount(), sim.time(), sim.owned());
    ParticleStore all = sim.gather(0);
    if (rank == 0) {
      if (boundary && all.countKind(kBoundary) > 0) writer->writeBoundary(all);
      f = writer->writeStep(sim.stepCount(), sim.time(), all);
    }
    return f;
  };
  // Probes: each rank evaluates its owned particles, rank 0 combines (probes.h).
  auto sampleProbes = [&](bool last) {
    probes.sampleDistributed(comm, sim.stepCount(), sim.time(), sim.owned(), last);
  };
  const double interval = cfg.output_interval;
  double next_out = interval;
  long long outputs = 1;
  if (restart) {
    if (rank == 0) {
      // Step files after the checkpoint belong to the interrupted continuation: superseded.
      removeStepFilesAfter(o.out, ckpt.step);
      writer->adoptExisting(ckpt.step);  // only rank 0 writes the XDMF series
      outputs = std::max<long long>(ckpt.outputs, static_cast<long long>(writer->stepFiles()));
    }
    MPI_CHECK(MPI_Bcast(&outputs, 1, MPI_LONG_LONG, 0, comm));
    next_out = ckpt.next_output;
    sim.restore(std::move(ckpt.particles), ckpt.time, ckpt.step, ckpt.dt);
    sim.initialise();
    logInfo(fmt::format("restarted from {} at step {}, t = {:.6g} s, on {} ranks", ckpt_path,
                        sim.stepCount(), sim.time(), size));
  } else {
    sim.initialise();
    writeStep(true);
    sampleProbes(false);
  }
  const std::string map =
      rankMap(comm, device_name, sim.owned().size(), sim.owned().countKind(kFluid));
  if (rank == 0) logInfo("ranks:\n" + map.substr(0, map.size() - 1));

  // Diagnostics (rank 0, from the gathered particles) of the start and end states.
  Diagnostics diag0;
  {
    const ParticleStore all = sim.gather(0);
    if (rank == 0) diag0 = computeDiagnostics(all, cfg, h, sim.stepCount(), sim.time());
  }
  auto diagnose = [&](const std::string& outcome, const std::string& msg) {
    const ParticleStore all = sim.gather(0);
    if (rank != 0) return;
    const Diagnostics d = computeDiagnostics(all, cfg, h, sim.stepCount(), sim.time());
    writeDiagnosticsFile(o.out + "/diagnostics.json", diag0, d, outcome, msg);
    logInfo(diagnosticsSummary(diag0, d));
  };
  // Checkpoints hold the global state (every rank's particles gathered on rank 0), so they
  // restart at any rank count; rank 0 writes them atomically (checkpoint.h).
  long long last_ckpt = restart ? sim.stepCount() : -1;
  auto checkpoint = [&]() {
    CheckpointState st;
    st.particles = sim.gather(0);
    st.time = sim.time();
    st.dt = sim.lastDt();
    st.step = sim.stepCount();
    st.outputs = outputs;
    st.next_output = next_out;
    st.scene_toml = resolved;
    st.scene_hash = ckpt_hash;
    const std::string path = o.out + "/" + checkpointName(st.step);
    if (rank == 0) {
      writeCheckpoint(path, st);
      pruneCheckpoints(o.out, cfg.checkpoint_keep);
    }
    last_ckpt = st.step;
    return path;
  };

  installStopHandlers();
  const long long ckpt_every = cfg.checkpoint_interval_steps;
  long long last_out_step = restart ? -1 : 0;
  ProgressLine progress(cfg.end_time);
  const std::size_t n = sim.globalCount();
  const auto t0 = std::chrono::steady_clock::now();
  const CommStats halo0 = sim.haloStats(), comm0 = sim.commStats();
  const DistributedSimulation::PhaseTimes phase0 = sim.phaseTimes();
  try {
    while (sim.time() < cfg.end_time && (cfg.max_steps == 0 || sim.stepCount() < cfg.max_steps)) {
      sim.step();
      sampleProbes(false);
      if (interval > 0 && sim.time() >= next_out - 1e-12) {
        writeStep(false);
        last_out_step = sim.stepCount();
        ++outputs;
        while (next_out <= sim.time() + 1e-12) next_out += interval;
      }
      if (ckpt_every > 0 && sim.stepCount() % ckpt_every == 0) checkpoint();
      progress.update(sim.stepCount(), sim.time(), sim.lastDt(), n);
      // A signal may reach only some ranks (or reach them in different steps), and wall clocks
      // differ: all ranks take the stop decision together, from the maximum over the ranks.
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      int stop[2] = {stopSignal(), cfg.checkpoint_wall_limit > 0 && wall >= cfg.checkpoint_wall_limit},
          any[2] = {0, 0};
      MPI_CHECK(MPI_Allreduce(stop, any, 2, MPI_INT, MPI_MAX, comm));
      if (any[0] != 0 || any[1] != 0) {
        sampleProbes(true);
        std::string step_file;
        if (interval > 0 && last_out_step != sim.stepCount()) {
          step_file = writeStep(false);
          ++outputs;
        }
        const std::string cp = last_ckpt == sim.stepCount()
                                   ? o.out + "/" + checkpointName(sim.stepCount())
                                   : checkpoint();
        const std::string reason = stopReason(any[0], cfg.checkpoint_wall_limit);
        progress.update(sim.stepCount(), sim.time(), sim.lastDt(), n, true);
        diagnose("stopped", reason);
        logInfo(fmt::format("{} at step {} (t = {:.6g} s): all {} ranks stopped; checkpoint "
                            "written to {}{}; continue (at any rank count) with: sph run {} "
                            "--out {} --restart latest",
                            reason, sim.stepCount(), sim.time(), size, cp,
                            step_file.empty() ? "" : ", output step to " + step_file,
                            o.scene_path, o.out));
        return 0;
      }
    }
  } catch (const SimulationError& e) {
    // Every rank throws it (the guards are all-reduced): write the state, then report.
    const std::string f = writeStep(false);
    if (rank == 0) logError(fmt::format("{}\n  the state at that step was written to {}", e.what(), f));
    diagnose("numerical_error", e.what());
    return 3;
  }
  sampleProbes(true);
  if (interval > 0 && next_out - interval < sim.time() - 1e-12 && last_out_step != sim.stepCount())
    writeStep(false), ++outputs;
  // A run that checkpoints ends with a checkpoint of its final state, so it can be extended.
  if (ckpt_every > 0 && last_ckpt != sim.stepCount()) checkpoint();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.update(sim.stepCount(), sim.time(), sim.lastDt(), n, true);
  diagnose("completed", "");
  // Communication per step: halo (build, ghost import, refreshes) and the rest (migration,
  // balance, reductions); time as the slowest rank's, bytes summed over the ranks.
  const double steps = double(std::max<long long>(sim.stepCount(), 1));
  const auto& ph = sim.phaseTimes();
  const double halo_s = sim.haloStats().seconds - halo0.seconds;
  const double comm_s = sim.commStats().seconds - comm0.seconds;
  const double dev_s = ph.device - phase0.device, xfer_s = ph.transfer - phase0.transfer;
  const double total_s = ph.total - phase0.total;
  const double host_s = std::max(0.0, total_s - dev_s - xfer_s - halo_s - comm_s);
  double loc[6] = {halo_s, comm_s, dev_s, xfer_s, host_s, total_s};
  double mx[6] = {0, 0, 0, 0, 0, 0};
  unsigned long long lb[2] = {sim.haloStats().bytes_sent - halo0.bytes_sent,
                              sim.commStats().bytes_sent - comm0.bytes_sent};
  unsigned long long sb[2] = {0, 0};
  unsigned long long ghosts = sim.numGhosts(), gsum = 0;
  MPI_CHECK(MPI_Allreduce(loc, mx, 6, MPI_DOUBLE, MPI_MAX, comm));
  MPI_CHECK(MPI_Allreduce(lb, sb, 2, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm));
  MPI_CHECK(MPI_Allreduce(&ghosts, &gsum, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm));
  logInfo(fmt::format("communication per step: halo {:.0f} bytes, {:.3f} ms; migration + "
                      "reductions {:.0f} bytes, {:.3f} ms (slowest rank); {} ghosts in all; "
                      "{} rebalances",
                      double(sb[0]) / steps, 1e3 * mx[0] / steps, double(sb[1]) / steps,
                      1e3 * mx[1] / steps, gsum, sim.decomposition().rebalances()));
  // One machine-readable line for jobs/scaling.sh (each part the slowest rank's).
  logInfo(fmt::format("phases per step (ms, slowest rank): device {:.3f} transfer {:.3f} halo "
                      "{:.3f} migration {:.3f} host {:.3f} total {:.3f}",
                      1e3 * mx[2] / steps, 1e3 * mx[3] / steps, 1e3 * mx[0] / steps,
                      1e3 * mx[1] / steps, 1e3 * mx[4] / steps, 1e3 * mx[5] / steps));
  logInfo(fmt::format("done: {} steps to t = {:.4f} s in {:.3f} s ({:.1f} steps/s, {:.3g} "
                      "particle-steps/s) on {} ranks; {} output steps in {}/series.xdmf",
                      sim.stepCount(), sim.time(), wall, sim.stepCount() / std::max(wall, 1e-9),
                      double(n) * sim.stepCount() / std::max(wall, 1e-9), size, outputs, o.out));
  return 0;
}

}  // namespace

int runDistributed(const SceneConfig& cfg, const DistributedRunOptions& o) {
  return runOrAbort(MPI_COMM_WORLD, [&] { return runDistributedImpl(cfg, o); });
}

}  // namespace sph::app
