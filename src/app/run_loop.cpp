// The one run loop of `sph run`, for any number of MPI ranks (one rank is the case with nothing
// to exchange). Every rank loads the scene and builds it identically; rank 0 prepares the output
// folder and writes every file (the ranks' particles are gathered to it, or written collectively
// with parallel HDF5 on more than one rank), so the output does not depend on the rank count.
// Checkpoints are global (gathered on rank 0) and restart at any rank count; SIGTERM / SIGUSR1 /
// the wall limit stop all ranks in the same step. Any exception on one rank ends the whole job
// with that rank's message.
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
#include <filesystem>

#include "app/run_control.h"
#include "app/run_setup.h"
#include "core/build_info.h"
#include "core/config.h"
#include "core/log.h"
#include "core/mpi_check.h"
#include "io/catalyst_adaptor.h"
#include "io/hdf5_writer.h"
#include "solver/diagnostics.h"
#include "app/frames.h"
#include "app/run_messages.h"
#include "solver/probes.h"
#include "solver/solver.h"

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

// Per step, the slowest rank's wall time by part of the exchange and the bytes each part moved
// (PCIe: host <-> device, summed over the ranks; MPI: sent, summed over the ranks), with the
// model bytes-per-particle x particles beside them.
void logCommunication(Simulation& sim, const Domain::Stats& s0,
                      const std::map<std::string, std::uint64_t>& x0, std::uint64_t syncs0) {
  MPI_Comm comm = sim.domain().comm();
  const Domain::Stats& s = sim.domain().stats();
  const double steps = double(std::max<std::uint64_t>(s.steps - s0.steps, 1));
  double t[4] = {s.t_migrate - s0.t_migrate, s.t_halo - s0.t_halo, s.t_sort - s0.t_sort,
                 s.t_refresh - s0.t_refresh};
  double tm[4] = {0, 0, 0, 0};
  MPI_CHECK(MPI_Allreduce(t, tm, 4, MPI_DOUBLE, MPI_MAX, comm));
  const auto x = sim.backend().transferBytes();
  auto delta = [&](const char* part) {
    const auto a = x.find(part), b = x0.find(part);
    return double((a == x.end() ? 0 : a->second) - (b == x0.end() ? 0 : b->second));
  };
  double loc[12] = {delta("migrants"), delta("ghosts"), delta("refresh"), delta("control"),
                    double(s.mpi_migrants - s0.mpi_migrants), double(s.mpi_ghosts - s0.mpi_ghosts),
                    double(s.mpi_refresh - s0.mpi_refresh), double(s.mpi_control - s0.mpi_control),
                    double(s.migrants - s0.migrants), double(s.ghosts - s0.ghosts),
                    double(s.pieces - s0.pieces), double(s.interior_pieces - s0.interior_pieces)};
  double sum[12] = {};
  MPI_CHECK(MPI_Allreduce(loc, sum, 12, MPI_DOUBLE, MPI_SUM, comm));
  for (double& v : sum) v /= steps;
  const int refreshes = sim.pcisph() ? 0 : 2;  // WCSPH: rho/p after each density pass
  logInfo(fmt::format(
      "exchange per step (all ranks): {:.0f} migrants, {:.0f} ghosts; PCIe bytes: migrants {:.0f} "
      "(model {} B x 2 x migrants = {:.0f}), ghosts {:.0f} (model {} B x 2 x ghosts = {:.0f}), "
      "refresh {:.0f}{}, control {:.0f}; MPI bytes: migrants {:.0f}, ghosts {:.0f}, refresh "
      "{:.0f}, control {:.0f}",
      sum[8], sum[9], sum[0], kMigrantBytes, 2.0 * kMigrantBytes * sum[8], sum[1], kGhostBytes,
      2.0 * kGhostBytes * sum[9], sum[2],
      refreshes ? fmt::format(" (model {} B x 2 x ghosts = {:.0f})", kRefreshRhoPBytes,
                              2.0 * kRefreshRhoPBytes * sum[9])
                : std::string(),
      sum[3], sum[4], sum[5], sum[6], sum[7]));
  // One machine-readable line for jobs/scaling.sh (each part the slowest rank's).
  logInfo(fmt::format("exchange ms per step (slowest rank): migrate {:.3f} halo {:.3f} sort "
                      "{:.3f} refresh {:.3f}; {} rebalances",
                      1e3 * tm[0] / steps, 1e3 * tm[1] / steps, 1e3 * tm[2] / steps,
                      1e3 * tm[3] / steps, s.rebalances));
  // The latencies a step pays: the host's waits for its device and the messages it sends.
  double lat[2] = {double(sim.backend().hostSyncs() - syncs0) / steps,
                   double(s.messages - s0.messages) / steps};
  double latm[2] = {0, 0};
  MPI_CHECK(MPI_Allreduce(lat, latm, 2, MPI_DOUBLE, MPI_MAX, comm));
  logInfo(fmt::format("per step and rank (the most of any rank): {:.1f} host synchronisations "
                      "with the device, {:.1f} MPI messages sent",
                      latm[0], latm[1]));
  // The halo time includes the interior pieces' fluid density where it ran during the exchange.
  logInfo(fmt::format("interior pieces (no ghost reaches them): {:.1f}% of {:.0f} per step; "
                      "their fluid density {}",
                      sum[10] > 0 ? 100.0 * sum[11] / sum[10] : 0.0, sum[10],
                      sim.interiorDuringExchange()
                          ? "ran during the ghost records' exchange"
                          : "ran after it (distribution.interior_during_exchange = off, or auto "
                            "on CPU ranks; continuity density, PCISPH or distribution.overlap = "
                            "false)"));
}

int runSceneImpl(const SceneConfig& cfg, const RunOptions& o) {
  MPI_Comm comm = MPI_COMM_WORLD;
  const int rank = mpiRank(comm), size = mpiSize(comm);
  if (o.quiet) setLogLevel(LogLevel::kQuiet);
  if (rank != 0) setLogLevel(LogLevel::kQuiet);  // errors still print, with the rank
  Scene scene;
  try {
    scene = buildScene(cfg);
  } catch (const ConfigError& e) {
    if (rank == 0) logError(e.what());
    return 2;
  }
  // Binary swap pairs ranks over log2 P rounds: it needs a power-of-two rank count.
  if (cfg.render_interval > 0 && size > 1 && cfg.render_compositing == "scalable" &&
      cfg.render_depth_compositing == "binary_swap" && (size & (size - 1)) != 0) {
    if (rank == 0)
      logError(fmt::format("render.depth_compositing = \"binary_swap\" needs a power-of-two "
                           "number of MPI ranks, not {}; use \"direct_send\" or \"auto\"",
                           size));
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
    // Open scenes: the scene's particles plus those emitted, minus those removed.
    const long long expect =
        (long long)scene.particles.size() + ckpt.emitted - ckpt.removed;
    if (ok && (long long)ckpt.particles.size() != expect) {
      ok = 0;
      error = fmt::format("--restart: checkpoint '{}' holds {} particles, the scene {}{}", ckpt_path,
                          ckpt.particles.size(), scene.particles.size(),
                          cfg.openScene() ? fmt::format(" + {} emitted - {} removed = {}",
                                                        ckpt.emitted, ckpt.removed, expect)
                                          : std::string());
    }
    if (ok && !ckpt.emitter_layers.empty() && ckpt.emitter_layers.size() != cfg.emitters.size()) {
      ok = 0;
      error = fmt::format("--restart: checkpoint '{}' holds the state of {} emitter(s), the scene "
                          "has {}",
                          ckpt_path, ckpt.emitter_layers.size(), cfg.emitters.size());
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
  bopt.gpu_debug = o.gpu_debug;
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
    if (o.backend != "cpu" && rank == 0)
      logNotice(fmt::format("no usable GPU ({}); using the CPU backend", why.empty() ? "not on every rank" : why));
    backend = makeCpuBackend(bopt);
    device_name = "cpu";
  }
  const std::string device = backend->name();
  if (all_cuda && rank == 0)
    logInfo(fmt::format("MPI CUDA-aware: {}; halo and migration data go through host memory "
                        "(device pointers are not passed to MPI)",
                        mpiCudaAware() ? "yes" : "no"));

  const RunMetadata meta = runMetadata(
      cfg, resolved, size == 1 ? device : fmt::format("{} x {} MPI ranks", device, size));
  const OutputFields fields = outputFields(cfg);
  logInfo(fmt::format("scene '{}' ({}): {} fluid + {} boundary particles, spacing {} m, h = {:.4g} "
                      "m, c0 = {:.4g} m/s, backend {} on {} MPI ranks; output to {}",
                      cfg.name, o.scene_path, scene.n_fluid, scene.n_boundary, cfg.spacing,
                      scene.phys.h, scene.phys.c0, device, size, o.out));

  // Parallel HDF5: every rank writes its own rows collectively; serial HDF5: rank 0 writes the
  // gathered particles. Either way one file per output step, ordered by id.
  const bool collective = size > 1 && OutputWriter::parallelAvailable();
  std::unique_ptr<OutputWriter> writer;
  if (rank == 0 || collective) writer = std::make_unique<OutputWriter>(o.out, meta, fields);
  ProbeRecorder probes(cfg, scene.phys, o.out, rank == 0, restart ? ckpt.step : -1);
  const double h = scene.phys.h;
  Simulation sim(comm, std::move(scene), std::move(backend));
  auto writeStep = [&](bool boundary) {
    std::string f;
    if (collective && !boundary)
      return writer->writeStepCollective(comm, sim.stepCount(), sim.time(), sim.snapshot());
    ParticleStore all = sim.gather(0);
    if (rank == 0) {
      if (boundary && all.countKind(kBoundary) > 0) writer->writeBoundary(all);
      f = writer->writeStep(sim.stepCount(), sim.time(), all);
    }
    return f;
  };
  // Probes: each rank evaluates its owned particles where they live (on the GPU: only the
  // sample's sums and terms are copied), rank 0 combines (probes.h).
  auto sampleProbes = [&](bool last) {
    if (!probes.due(sim.stepCount(), last)) return;  // the same answer on every rank
    probes.setCounts((long long)sim.emittedCount(), (long long)sim.removedCount());
    if (size == 1)
      probes.sample(sim.stepCount(), sim.time(), sim.backend(), last);
    else
      probes.sampleDistributed(comm, sim.stepCount(), sim.time(), sim.backend(), last);
  };

  const double interval = cfg.output_interval;
  double next_out = interval;
  long long outputs = 1, outputs_before = 0;
  const long long first_step = restart ? ckpt.step : 0;
  // The energies of the run's step 0 (a restart's from its checkpoint): the whole-run drift.
  double start_kinetic = restart ? ckpt.start_kinetic : 0, start_potential = restart ? ckpt.start_potential : 0;
  if (restart) {
    if (rank == 0) {
      // Step files after the checkpoint belong to the interrupted continuation: superseded.
      removeStepFilesAfter(o.out, ckpt.step);
      writer->adoptExisting(ckpt.step);  // only rank 0 writes the XDMF series
      outputs = std::max<long long>(ckpt.outputs, static_cast<long long>(writer->stepFiles()));
    }
    MPI_CHECK(MPI_Bcast(&outputs, 1, MPI_LONG_LONG, 0, comm));
    outputs_before = outputs;
    next_out = ckpt.next_output;
    EmitterState emit;
    const bool saved_emitters = !ckpt.emitter_layers.empty();
    if (saved_emitters) {
      emit.layers.assign(ckpt.emitter_layers.begin(), ckpt.emitter_layers.end());
      emit.next_id = std::uint64_t(ckpt.next_id);
      emit.emitted = std::uint64_t(ckpt.emitted);
    }
    sim.restore(std::move(ckpt.particles), ckpt.time, ckpt.step, ckpt.dt, ckpt.dt_limit,
                saved_emitters ? &emit : nullptr, std::uint64_t(ckpt.removed));
    sim.initialise();
    logInfo(fmt::format("restarted from {} at step {}, t = {:.6g} s, on {} ranks", ckpt_path,
                        sim.stepCount(), sim.time(), size));
  } else {
    sim.initialise();
    writeStep(true);
    sampleProbes(false);
  }
  if (size > 1) {
    const ParticleStore mine = sim.snapshot();
    const std::string map = rankMap(comm, device_name, mine.size(), mine.countKind(kFluid));
    if (rank == 0) logInfo("ranks:\n" + map.substr(0, map.size() - 1));
  }
  // Frames (render.interval): the state after every k-th step, and the initial state. On
  // several ranks every rank takes part (render/compositor.h: exact or scalable compositing);
  // the fluid ghosts first take their owners' positions at the step's end.
  std::unique_ptr<FrameWriter> frames;
  const long long frame_every = cfg.render_interval;
  auto writeFrame = [&] {
    sim.refreshGhostPositions();
    frames->write(sim.stepCount(), sim.backend());
  };
  if (frame_every > 0) {
    try {
      frames = std::make_unique<FrameWriter>(cfg, o.out + "/frames", sim.backend(), comm,
                                             all_cuda ? bopt.device : -1);
      if (sim.stepCount() % frame_every == 0) writeFrame();
    } catch (const ConfigError& e) {  // every rank throws it (frames.h)
      logError(e.what());
      return 2;
    } catch (const std::exception& e) {
      // A failure of the first frame on one rank alone would leave the others waiting in the
      // next collective: under MPI it ends the job (runOrAbort) with that rank's message.
      if (size > 1 && frames) throw;
      logError(fmt::format("render.interval = {}: cannot render frames: {}", frame_every, e.what()));
      return 1;
    }
  }

  // Catalyst (catalyst.interval): every rank hands its owned particles, with their surface
  // flags, to the scene's pipelines: the initial state and every k-th step (io/catalyst_adaptor.h;
  // collective). A pipeline that fails ends the run with exit 1 on every rank.
  std::unique_ptr<CatalystAdaptor> catalyst;
  const long long catalyst_every = cfg.has_catalyst ? cfg.catalyst_interval : 0;
  // This rank's seconds: the snapshot (ghost positions, download, surface flags) of the calls
  // after the first, and the whole of the calls made inside the step loop.
  double catalyst_snapshot_s = 0, catalyst_in_loop_s = 0;
  bool in_loop = false;
  auto runCatalyst = [&] {
    using Clock = std::chrono::steady_clock;
    const auto c0 = Clock::now();
    sim.refreshGhostPositions();
    std::vector<std::uint8_t> surface;
    const ParticleStore mine = sim.snapshotWithSurface(surface);
    if (catalyst->totals().calls > 0)
      catalyst_snapshot_s += std::chrono::duration<double>(Clock::now() - c0).count();
    catalyst->coprocess(sim.stepCount(), sim.time(), mine, surface);
    if (in_loop) catalyst_in_loop_s += std::chrono::duration<double>(Clock::now() - c0).count();
  };
  if (catalyst_every > 0) {
    try {
      // Absolute paths: what ParaView's Python does with the working folder is its own.
      std::vector<std::string> scripts;
      for (const auto& f : cfg.catalyst_scripts)
        scripts.push_back(std::filesystem::absolute(f).lexically_normal().string());
      catalyst = std::make_unique<CatalystAdaptor>(
          scripts, comm, std::filesystem::absolute(o.out + "/catalyst").lexically_normal().string());
      if (sim.stepCount() % catalyst_every == 0) runCatalyst();
    } catch (const CatalystError& e) {  // every rank throws it
      logError(e.what());
      return 1;
    }
  }

  // Diagnostics (rank 0, from the gathered particles) of the start and end states.
  Diagnostics diag0;
  {
    const ParticleStore all = sim.gather(0);
    if (rank == 0) diag0 = computeDiagnostics(all, cfg, h, sim.stepCount(), sim.time());
    if (cfg.openScene())
      diag0.emitted = (long long)sim.emittedCount(), diag0.removed = (long long)sim.removedCount();
    if (!restart) start_kinetic = diag0.kinetic, start_potential = diag0.potential;
  }
  auto diagnose = [&](const std::string& outcome, const std::string& msg) {
    const ParticleStore all = sim.gather(0);
    if (rank != 0) return;
    Diagnostics d = computeDiagnostics(all, cfg, h, sim.stepCount(), sim.time());
    if (cfg.openScene())
      d.emitted = (long long)sim.emittedCount(), d.removed = (long long)sim.removedCount();
    const double run_drift = wholeRunEnergyDrift(start_kinetic, start_potential, d.energy());
    writeDiagnosticsFile(o.out + "/diagnostics.json", diag0, d, outcome, msg, run_drift);
    if (restart) logInfo(fmt::format("  energy drift over the whole run (from step 0): {:+.4g}", run_drift));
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
    st.dt_limit = sim.dtLimit();
    st.step = sim.stepCount();
    st.outputs = outputs;
    st.next_output = next_out;
    st.scene_toml = resolved;
    st.scene_hash = ckpt_hash;
    st.start_kinetic = start_kinetic;
    st.start_potential = start_potential;
    const EmitterState& es = sim.emitterState();
    st.emitter_layers.assign(es.layers.begin(), es.layers.end());
    st.next_id = (long long)es.next_id;
    st.emitted = (long long)es.emitted;
    st.removed = (long long)sim.removedCount();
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
  // Open scenes: the count changes (emitters, outflow), kept by the Simulation on every rank.
  const long long removed_shown = cfg.outflow == "remove" ? 0 : -1;
  auto removedNow = [&] { return removed_shown < 0 ? -1LL : (long long)sim.removedCount(); };
  const auto t0 = std::chrono::steady_clock::now();
  const Domain::Stats dist0 = sim.domain().stats();
  const auto xfer0 = sim.backend().transferBytes();
  const std::uint64_t syncs0 = sim.backend().hostSyncs();
  in_loop = true;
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
      if (frames && sim.stepCount() % frame_every == 0) writeFrame();
      if (catalyst && sim.stepCount() % catalyst_every == 0) runCatalyst();
      if (ckpt_every > 0 && sim.stepCount() % ckpt_every == 0) checkpoint();
      progress.update(sim.stepCount(), sim.time(), sim.lastDt(), sim.particleCount(), false,
                      removedNow());
      // A signal may reach only some ranks (or reach them in different steps), and wall clocks
      // differ: all ranks take the stop decision together, from the maximum over the ranks.
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      int stop[2] = {stopSignal(), cfg.checkpoint_wall_limit > 0 && wall >= cfg.checkpoint_wall_limit},
          any[2] = {stop[0], stop[1]};
      if (size > 1) MPI_CHECK(MPI_Allreduce(stop, any, 2, MPI_INT, MPI_MAX, comm));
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
        progress.update(sim.stepCount(), sim.time(), sim.lastDt(), sim.particleCount(), true,
                        removedNow());
        diagnose("stopped", reason);
        logInfo(fmt::format("{} at step {} (t = {:.6g} s): {} stopped; checkpoint "
                            "written to {}{}; continue (at any rank count) with: {}",
                            reason, sim.stepCount(), sim.time(),
                            size == 1 ? std::string("the run") : fmt::format("all {} ranks", size), cp,
                            step_file.empty() ? "" : ", output step to " + step_file,
                            restartCommand(o.out)));
        return 0;
      }
    }
  } catch (const SimulationError& e) {
    // Every rank throws it (the guards are all-reduced): write the state, then report.
    const std::string f = writeStep(false);
    if (rank == 0) logError(fmt::format("{}\n  the state at that step was written to {}", e.what(), f));
    diagnose("numerical_error", e.what());
    return 3;
  } catch (const CatalystError& e) {  // every rank throws it (the outcome is all-reduced)
    logError(fmt::format("{}; the run stopped at step {} (t = {:.6g} s)", e.what(),
                         sim.stepCount(), sim.time()));
    return 1;
  }
  sampleProbes(true);
  if (interval > 0 && next_out - interval < sim.time() - 1e-12 && last_out_step != sim.stepCount())
    writeStep(false), ++outputs;
  // A run that checkpoints ends with a checkpoint of its final state, so it can be extended.
  if (ckpt_every > 0 && last_ckpt != sim.stepCount()) checkpoint();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.update(sim.stepCount(), sim.time(), sim.lastDt(), sim.particleCount(), true,
                  removedNow());
  diagnose("completed", "");
  if (size > 1) logCommunication(sim, dist0, xfer0, syncs0);
  if (frames && frames->totals().frames > 0) {
    const FrameTotals& ft = frames->totals();
    const double k = double(ft.frames);
    logInfo(fmt::format("render ms per frame (rank 0, {} frames{}): extract {:.2f} field {:.2f} "
                        "composite {:.2f} raycast {:.2f} png {:.2f}",
                        ft.frames, size > 1 ? fmt::format(", composited over {} ranks", size) : "",
                        ft.extract_ms / k, ft.field_ms / k, ft.composite_ms / k,
                        ft.raycast_ms / k, ft.write_ms / k));
  }
  if (catalyst && catalyst->totals().calls > 0) {
    // Per call, the slowest rank's seconds by part (the first call apart: it builds the
    // pipelines), against rank 0's mean step without the Catalyst calls.
    const CatalystTotals& ct = catalyst->totals();
    double mine[4] = {ct.first_s, catalyst_snapshot_s, ct.convert_s, ct.coprocess_s};
    double slowest[4] = {0, 0, 0, 0};
    MPI_CHECK(MPI_Allreduce(mine, slowest, 4, MPI_DOUBLE, MPI_MAX, comm));
    const double later = double(std::max<long long>(ct.calls - 1, 1));
    const long long steps = sim.stepCount() - first_step;
    logInfo(fmt::format(
        "catalyst ms per call (slowest rank{}): first call {:.1f} (pipeline set-up); the {} "
        "later: snapshot + surface {:.2f}, to vtkPolyData {:.2f}, pipelines {:.2f}, total {:.2f}; "
        "step without Catalyst {:.2f} ms (mean of {} steps)",
        size > 1 ? fmt::format(", {} ranks", size) : "", 1e3 * slowest[0], ct.calls - 1,
        1e3 * slowest[1] / later, 1e3 * slowest[2] / later, 1e3 * slowest[3] / later,
        1e3 * (slowest[1] + slowest[2] + slowest[3]) / later,
        steps > 0 ? 1e3 * std::max(wall - catalyst_in_loop_s, 0.0) / double(steps) : 0.0, steps));
  }
  logInfo(runDoneMessage(RunTotals{first_step, sim.stepCount(), sim.time(), wall,
                                   std::size_t(sim.particleCount()), outputs,
                                   outputs_before, o.out}) +
          (size > 1 ? fmt::format(" ({} MPI ranks)", size) : std::string()));
  if (sim.pcisph() && rank == 0) {
    const PcisphStats& ps = sim.pcisphStats();
    logInfo(fmt::format("PCISPH: {:.2f} iterations per step (most {} in one solve), largest "
                        "density error {:.3g}% (target {:.3g}%), {} step(s) ended above the "
                        "target, {} step(s) retried with a smaller dt, smallest dt {:.3g} s",
                        ps.meanIterations(), ps.max_iterations_used, 100.0 * ps.max_density_error,
                        100.0 * cfg.density_error, ps.cap_hits, ps.retries, ps.min_dt));
  }
  if (probes.active())
    logInfo(fmt::format("probes: {} ({:.2f} s of sampling)", probes.path(), probes.samplingSeconds()));
  return 0;
}

}  // namespace

int runScene(const SceneConfig& cfg, const RunOptions& o) {
  return runOrAbort(MPI_COMM_WORLD, [&] { return runSceneImpl(cfg, o); });
}

}  // namespace sph::app
