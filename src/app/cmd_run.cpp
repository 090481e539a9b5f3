// sph run SCENE: load and validate the scene, build particles, step to the end time, and write
// HDF5 + XDMF output with the resolved scene beside it.
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "app/commands.h"
#include "app/run_setup.h"
#include "core/build_info.h"
#include "core/config.h"
#include "core/log.h"
#include "core/mpi_check.h"
#include "io/hdf5_writer.h"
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
};

}  // namespace

// Files a previous run of ours leaves in an output folder.
bool isOurOutput(const fs::path& p) {
  const std::string n = p.filename().string();
  return (n.rfind("step_", 0) == 0 && p.extension() == ".h5") || n == "series.xdmf" ||
         n == "boundary.h5" || n == "scene.toml" || n == "run.log";
}

// Prepares the output folder: refuses to touch a non-empty folder without --overwrite, and
// checks that it is writable before any simulation work starts.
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
    if (nonempty)
      for (const auto& e : fs::directory_iterator(dir))
        if (isOurOutput(e.path())) fs::remove(e.path(), ec);
  } else {
    fs::create_directories(dir, ec);
    if (ec)
      throw ConfigError(fmt::format("cannot create output folder '{}': {}", dir, ec.message()));
  }
  if (access(dir.c_str(), W_OK) != 0)
    throw ConfigError(fmt::format("output folder '{}' is not writable: {}", dir, std::strerror(errno)));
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
  if (mpiSize() > 1) return runDistributed(cfg, DistributedRunOptions{a.scene, out, a.backend, a.overwrite});
  std::unique_ptr<Backend> backend;
  Scene scene;
  try {
    scene = buildScene(cfg);
    prepareOutputDir(out, a.overwrite);
    backend = selectBackend(a.backend, cfg.max_block_particles, a.gpu_debug);
  } catch (const ConfigError& e) {
    logError(e.what());
    return 2;
  }
  const std::string resolved = resolvedSceneToml(cfg);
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
  Simulation sim(std::move(scene), std::move(backend), cfg.max_block_particles);
  sim.initialise();
  {
    ParticleStore s = sim.snapshot();
    if (s.countKind(kBoundary) > 0) writer.writeBoundary(s);
    writer.writeStep(0, 0.0, s);
  }
  const double interval = cfg.output_interval;
  double next_out = interval;
  int outputs = 1;
  ProgressLine progress(cfg.end_time);
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = sim.backend().size();
  try {
    while (sim.time() < cfg.end_time && (cfg.max_steps == 0 || sim.stepCount() < cfg.max_steps)) {
      sim.step();
      if (interval > 0 && sim.time() >= next_out - 1e-12) {
        writer.writeStep(sim.stepCount(), sim.time(), sim.snapshot());
        ++outputs;
        while (next_out <= sim.time() + 1e-12) next_out += interval;
      }
      progress.update(sim.stepCount(), sim.time(), sim.lastDt(), n);
    }
  } catch (const SimulationError& e) {
    // Keep what was computed: the state at the failing step goes out as a last output step.
    const std::string f = writer.writeStep(sim.stepCount(), sim.time(), sim.snapshot());
    logError(fmt::format("{}\n  the state at that step was written to {}", e.what(), f));
    return 3;
  }
  if (interval > 0 && outputs > 0) {
    // Always finish with the final state.
    ParticleStore last = sim.snapshot();
    if (next_out - interval < sim.time() - 1e-12)
      writer.writeStep(sim.stepCount(), sim.time(), last), ++outputs;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.update(sim.stepCount(), sim.time(), sim.lastDt(), n, true);
  logInfo(fmt::format("done: {} steps to t = {:.4f} s in {:.1f} s ({:.1f} steps/s, {:.3g} "
                      "particle-steps/s); {} output steps in {}/series.xdmf",
                      sim.stepCount(), sim.time(), wall, sim.stepCount() / std::max(wall, 1e-9),
                      double(n) * sim.stepCount() / std::max(wall, 1e-9), outputs, out));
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
  cmd->footer("Scene keys (section.key  type  unit  default  range  description):\n" + schemaHelp());
  return [a]() { return doRun(*a); };
}

}  // namespace sph::app
