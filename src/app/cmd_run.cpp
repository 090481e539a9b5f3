// sph run SCENE: load and validate the scene, build particles, step to the end time, and write
// HDF5 + XDMF output with the resolved scene beside it.
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "app/commands.h"
#include "app/frames.h"
#include "app/run_control.h"
#include "app/run_setup.h"
#include "core/build_info.h"
#include "core/config.h"
#include "core/log.h"
#include "core/mpi_check.h"
#include "io/checkpoint.h"
#include "io/hdf5_writer.h"
#include "io/output_files.h"
#include "solver/probes.h"
#include "solver/diagnostics.h"
#include "solver/solver.h"

namespace sph::app {

namespace fs = std::filesystem;

namespace {

struct RunArgs {
  std::string scene;
  std::vector<std::string> sets;
  std::string out;
  std::string backend = "auto";
  long long max_steps = -1;
  bool gpu_debug = false;
  bool overwrite = false;
  bool quiet = false;
  bool distributed = false;  // the MPI driver even on one rank (measures its overhead)
  std::string restart;  // "latest" or a checkpoint file; "" = a new run
};

}  // namespace

// Prepares the output folder: refuses to touch a non-empty folder without --overwrite, and
// checks that it is writable before any simulation work starts. --overwrite removes our results
// only (io/output_files.h says how a file is told to be ours, and why the marker), and refuses,
// removing nothing, when a file of a name that a run writes is there but is not ours: the run
// would replace it. The folder gets the marker file (kOutputMarker).
void prepareOutputDir(const std::string& dir, bool overwrite) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec))
      throw ConfigError(fmt::format("output path '{}' exists and is not a folder", dir));
    bool nonempty = fs::directory_iterator(dir, ec) != fs::directory_iterator();
    if (nonempty && !overwrite)
      throw ConfigError(fmt::format("output folder '{}' is not empty; pass --overwrite to replace "
                                    "its results or choose another --out",
                                    dir));
    if (nonempty) {
      const bool marker = fs::exists(fs::path(dir) / kOutputMarker, ec);
      std::vector<fs::path> ours;
      for (const auto& e : fs::directory_iterator(dir)) {
        if (!isOutputFileName(e.path().filename().string())) continue;
        const std::string why = notOurFileReason(e.path().string(), marker);
        if (!why.empty())
          throw ConfigError(fmt::format(
              "--overwrite: '{}' was not written by sph ({}), and a run writes a file of that "
              "name; nothing was removed. Move it away or choose another --out",
              e.path().string(), why));
        ours.push_back(e.path());
      }
      for (const auto& f : ours) fs::remove(f, ec);
      // Frames: frames/frame_NNNNNN.png, only in a folder that a run prepared.
      if (marker && fs::is_directory(fs::path(dir) / "frames", ec))
        for (const auto& e : fs::directory_iterator(fs::path(dir) / "frames"))
          if (e.path().filename().string().rfind("frame_", 0) == 0 && e.path().extension() == ".png")
            fs::remove(e.path(), ec);
    }
  } else {
    fs::create_directories(dir, ec);
    if (ec)
      throw ConfigError(fmt::format("cannot create output folder '{}': {}", dir, ec.message()));
  }
  if (access(dir.c_str(), W_OK) != 0)
    throw ConfigError(fmt::format("output folder '{}' is not writable: {}", dir, std::strerror(errno)));
  std::ofstream marker((fs::path(dir) / kOutputMarker).string());
  marker << outputMarkerText();
  if (!marker)
    throw ConfigError(fmt::format("output folder '{}': cannot write {}", dir, kOutputMarker));
}

void writeText(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    f << text;
    if (!f) throw std::runtime_error(fmt::format("cannot write '{}'", tmp));
  }
  fs::rename(tmp, path);
}

namespace {

int doRun(const RunArgs& a) {
  if (a.quiet) setLogLevel(LogLevel::kQuiet);
  SceneConfig cfg;
  try {
    cfg = loadScene(a.scene, a.sets);
  } catch (const ConfigError& e) {
    logError(e.what());
    return 2;
  }
  if (a.max_steps >= 0) cfg.max_steps = a.max_steps;
  const std::string out = a.out.empty() ? fmt::format("out/{}", cfg.name) : a.out;
  const bool restart = !a.restart.empty();
  if ((mpiSize() > 1 || a.distributed) && cfg.solver == "pcisph") {
    // The pressure iterations would need a halo exchange of x*, rho* and p per iteration.
    if (mpiRank() == 0)
      logError(fmt::format("{}: solver.method = \"pcisph\" is not supported with more than one MPI "
                           "rank ({} ranks); run it on one rank, or use solver.method = \"wcsph\"",
                           a.scene, mpiSize()));
    return 2;
  }
  if (cfg.render_interval > 0 && (mpiSize() > 1 || a.distributed)) {
    if (mpiRank() == 0)
      logError(fmt::format("{}: render.interval = {}: frames are not rendered in runs with more "
                           "than one MPI rank yet ({} ranks); render the output afterwards with "
                           "sph render OUTDIR",
                           a.scene, cfg.render_interval, mpiSize()));
    return 2;
  }
  if (cfg.render_interval > 0 && !renderAvailable()) {
    logError(fmt::format("{}: render.interval = {} asks for frames, but {}; set render.interval "
                         "= 0 or rebuild with SPH_ENABLE_EGL=ON",
                         a.scene, cfg.render_interval, renderUnavailableReason()));
    return 2;
  }
  if (mpiSize() > 1 || a.distributed)
    return runDistributed(cfg, DistributedRunOptions{a.scene, out, a.backend, a.overwrite, a.restart});
  const std::string resolved = resolvedSceneToml(cfg);
  const std::string ckpt_hash = restartSceneHash(cfg);

  // Restart: the checkpoint must exist, be intact and belong to this scene before anything is
  // written.
  CheckpointState ckpt;
  std::string ckpt_path;
  if (restart) {
    std::string error;
    if (!loadRestartCheckpoint(out, a.restart, a.scene, ckpt_hash, &ckpt, &ckpt_path, &error)) {
      logError(error);
      return 2;
    }
  }

  std::unique_ptr<Backend> backend;
  Scene scene;
  try {
    scene = buildScene(cfg);
    if (restart) {
      if (access(out.c_str(), W_OK) != 0)
        throw ConfigError(fmt::format("output folder '{}' is not writable: {}", out, std::strerror(errno)));
      if (ckpt.particles.size() != scene.particles.size())
        throw ConfigError(fmt::format("--restart: checkpoint '{}' holds {} particles, the scene {}",
                                      ckpt_path, ckpt.particles.size(), scene.particles.size()));
    } else {
      prepareOutputDir(out, a.overwrite);
    }
    backend = selectBackend(a.backend, cfg.max_block_particles, a.gpu_debug);
  } catch (const ConfigError& e) {
    logError(e.what());
    return 2;
  }
  writeText(out + "/scene.toml", resolved);

  const RunMetadata meta = runMetadata(cfg, resolved, backend->name());
  const OutputFields fields = outputFields(cfg);

  logInfo(fmt::format("scene '{}' ({}): {} fluid + {} boundary particles, spacing {} m, h = {:.4g} m, "
                      "c0 = {:.4g} m/s, backend {}",
                      cfg.name, a.scene, scene.n_fluid, scene.n_boundary, cfg.spacing,
                      scene.phys.h, scene.phys.c0, backend->name()));
  logInfo(fmt::format("grid: cell {:.4g} m, blocks of 2^{} cells = {:.4g} m (support {:.4g} m); "
                      "output to {}",
                      scene.phys.grid.cell, scene.phys.grid.block_shift,
                      scene.phys.grid.cell * float(1 << scene.phys.grid.block_shift),
                      2.0 * scene.phys.h, out));

  OutputWriter writer(out, meta, fields);
  ProbeRecorder probes(cfg, scene.phys, out, true, restart ? ckpt.step : -1);
  Simulation sim(std::move(scene), std::move(backend), cfg.max_block_particles);
  const double interval = cfg.output_interval;
  double next_out = interval;
  long long outputs = 1;
  if (restart) {
    // Step files after the checkpoint belong to the interrupted continuation: superseded.
    removeStepFilesAfter(out, ckpt.step);
    writer.adoptExisting(ckpt.step);
    next_out = ckpt.next_output;
    // The step files listed now (the checkpoint's own count misses a final output step written
    // after it).
    outputs = std::max<long long>(ckpt.outputs, static_cast<long long>(writer.stepFiles()));
    sim.restore(std::move(ckpt.particles), ckpt.time, ckpt.step, ckpt.dt, ckpt.dt_limit);
    sim.initialise();
    logInfo(fmt::format("restarted from {} at step {}, t = {:.6g} s", ckpt_path, sim.stepCount(),
                        sim.time()));
  } else {
    sim.initialise();
    ParticleStore s = sim.snapshot();
    if (s.countKind(kBoundary) > 0) writer.writeBoundary(s);
    writer.writeStep(0, 0.0, s);
    probes.sample(0, 0.0, [&] { return s; });
  }
  auto sampleProbes = [&](bool last) {
    probes.sample(sim.stepCount(), sim.time(), [&] { return sim.snapshot(); }, last);
  };

  // Frames (render.interval): the state after every k-th step, and the initial state.
  std::unique_ptr<FrameWriter> frames;
  const long long frame_every = cfg.render_interval;
  if (frame_every > 0) {
    try {
      frames = std::make_unique<FrameWriter>(cfg, out + "/frames", sim.backend());
      if (sim.stepCount() % frame_every == 0) frames->write(sim.stepCount(), sim.backend());
    } catch (const ConfigError& e) {
      logError(e.what());
      return 2;
    } catch (const std::exception& e) {
      logError(fmt::format("render.interval = {}: cannot render frames: {}", frame_every, e.what()));
      return 1;
    }
  }
  // Diagnostics of the state this run starts from, and of the end state (diagnostics.json).
  const double h = sim.scene().phys.h;
  const Diagnostics diag0 = computeDiagnostics(sim.snapshot(), cfg, h, sim.stepCount(), sim.time());
  auto diagnose = [&](const ParticleStore& s, const std::string& outcome, const std::string& msg) {
    const Diagnostics d = computeDiagnostics(s, cfg, h, sim.stepCount(), sim.time());
    writeDiagnosticsFile(out + "/diagnostics.json", diag0, d, outcome, msg);
    logInfo(diagnosticsSummary(diag0, d));
  };

  long long last_ckpt = restart ? sim.stepCount() : -1;
  auto checkpoint = [&]() {
    CheckpointState st;
    st.particles = sim.snapshot();
    st.time = sim.time();
    st.dt = sim.lastDt();
    st.dt_limit = sim.dtLimit();
    st.step = sim.stepCount();
    st.outputs = outputs;
    st.next_output = next_out;
    st.scene_toml = resolved;
    st.scene_hash = ckpt_hash;
    const std::string path = out + "/" + checkpointName(st.step);
    writeCheckpoint(path, st);
    pruneCheckpoints(out, cfg.checkpoint_keep);
    last_ckpt = st.step;
    return path;
  };

  installStopHandlers();
  const long long ckpt_every = cfg.checkpoint_interval_steps;
  long long last_out_step = restart ? -1 : 0;
  ProgressLine progress(cfg.end_time);
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = sim.backend().size();
  try {
    while (sim.time() < cfg.end_time && (cfg.max_steps == 0 || sim.stepCount() < cfg.max_steps)) {
      sim.step();
      sampleProbes(false);
      if (interval > 0 && sim.time() >= next_out - 1e-12) {
        writer.writeStep(sim.stepCount(), sim.time(), sim.snapshot());
        last_out_step = sim.stepCount();
        ++outputs;
        while (next_out <= sim.time() + 1e-12) next_out += interval;
      }
      if (frames && sim.stepCount() % frame_every == 0) frames->write(sim.stepCount(), sim.backend());
      if (ckpt_every > 0 && sim.stepCount() % ckpt_every == 0) checkpoint();
      progress.update(sim.stepCount(), sim.time(), sim.lastDt(), n);
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const int sig = stopSignal();
      const bool wall_out = cfg.checkpoint_wall_limit > 0 && wall >= cfg.checkpoint_wall_limit;
      if (sig != 0 || wall_out) {
        sampleProbes(true);
        std::string step_file;
        if (interval > 0 && last_out_step != sim.stepCount()) {
          step_file = writer.writeStep(sim.stepCount(), sim.time(), sim.snapshot());
          ++outputs;
        }
        const std::string cp = last_ckpt == sim.stepCount()
                                   ? out + "/" + checkpointName(sim.stepCount())
                                   : checkpoint();
        const std::string why = stopReason(sig, cfg.checkpoint_wall_limit);
        progress.update(sim.stepCount(), sim.time(), sim.lastDt(), n, true);
        diagnose(sim.snapshot(), "stopped", why);
        logInfo(fmt::format("{} at step {} (t = {:.6g} s): checkpoint written to {}{}; continue "
                            "with: sph run {} --out {} --restart latest",
                            why, sim.stepCount(), sim.time(), cp,
                            step_file.empty() ? "" : ", output step to " + step_file, a.scene, out));
        return 0;
      }
    }
  } catch (const SimulationError& e) {
    // Keep what was computed: the state at the failing step goes out as a last output step.
    const ParticleStore last = sim.snapshot();
    const std::string f = writer.writeStep(sim.stepCount(), sim.time(), last);
    logError(fmt::format("{}\n  the state at that step was written to {}", e.what(), f));
    diagnose(last, "numerical_error", e.what());
    return 3;
  }
  sampleProbes(true);
  ParticleStore last = sim.snapshot();
  if (interval > 0 && outputs > 0) {
    // Always finish with the final state.
    if (next_out - interval < sim.time() - 1e-12 && last_out_step != sim.stepCount())
      writer.writeStep(sim.stepCount(), sim.time(), last), ++outputs;
  }
  // A run that checkpoints ends with a checkpoint of its final state, so it can be extended.
  if (ckpt_every > 0 && last_ckpt != sim.stepCount()) checkpoint();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.update(sim.stepCount(), sim.time(), sim.lastDt(), n, true);
  diagnose(last, "completed", "");
  logInfo(fmt::format("done: {} steps to t = {:.4f} s in {:.3f} s ({:.1f} steps/s, {:.3g} "
                      "particle-steps/s); {} output steps in {}/series.xdmf",
                      sim.stepCount(), sim.time(), wall, sim.stepCount() / std::max(wall, 1e-9),
                      double(n) * sim.stepCount() / std::max(wall, 1e-9), outputs, out));
  if (sim.pcisph()) {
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

std::function<int()> addRunCommand(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  auto* cmd = app.add_subcommand("run", "Run a scene (TOML) and write HDF5/XDMF output");
  cmd->add_option("scene", a->scene, "Scene file (TOML), e.g. configs/dam_break.toml")->required();
  cmd->add_option("--set", a->sets, "Override a scene key: section.key=value (repeatable)");
  cmd->add_option("--out", a->out, "Output folder (default out/<scene name>)");
  cmd->add_option("--backend", a->backend, "auto (CUDA when a GPU is usable), cpu or cuda")
      ->check(CLI::IsMember({"auto", "cpu", "cuda"}));
  cmd->add_option("--max-steps", a->max_steps, "Stop after this many steps (overrides time.max_steps)");
  cmd->add_flag("--gpu-debug", a->gpu_debug, "Synchronise and check after every GPU launch");
  cmd->add_flag("--overwrite", a->overwrite, "Replace the results in an existing output folder");
  cmd->add_flag("-q,--quiet", a->quiet, "Print only errors");
  cmd->add_flag("--distributed", a->distributed,
                "Use the MPI driver (halo, migration) even on one rank, to measure its overhead");
  cmd->add_option("--restart", a->restart,
                  "Continue from a checkpoint in the existing --out folder: 'latest' or a "
                  "checkpoint file (written at any MPI rank count)");
  cmd->footer("Scene keys (section.key  type  unit  default  range  description):\n" + schemaHelp());
  return [a]() { return doRun(*a); };
}

}  // namespace sph::app
