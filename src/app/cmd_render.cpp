// sph render OUTDIR: re-renders the saved HDF5 steps of a run (step_NNNNNN.h5) offline, with the
// run's resolved scene (OUTDIR/scene.toml) and any --set overrides (another camera, transfer
// function, field resolution, ...). Frames go to OUTDIR/frames unless --frames says otherwise.
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "app/commands.h"
#include "app/frames.h"
#include "app/run_setup.h"
#include "core/config.h"
#include "core/log.h"
#include "core/scene.h"
#include "io/hdf5_writer.h"

namespace sph::app {

namespace fs = std::filesystem;

namespace {

struct RenderArgs {
  std::string dir;
  std::vector<std::string> sets;
  std::string frames;
  std::string backend = "auto";
  int every = 1;
  bool overwrite = false;
  bool quiet = false;
};

int doRender(const RenderArgs& a) {
  if (a.quiet) setLogLevel(LogLevel::kQuiet);
  if (!renderAvailable()) {
    logError("sph render: " + renderUnavailableReason());
    return 2;
  }
  std::error_code ec;
  if (!fs::is_directory(a.dir, ec)) {
    logError(fmt::format("sph render: '{}' is not an output folder", a.dir));
    return 2;
  }
  const std::string scene_path = a.dir + "/scene.toml";
  SceneConfig cfg;
  try {
    cfg = loadScene(scene_path, a.sets);
  } catch (const ConfigError& e) {
    logError(e.what());
    return 2;
  }
  std::vector<std::pair<long long, std::string>> steps;
  for (const auto& e : fs::directory_iterator(a.dir, ec)) {
    const std::string n = e.path().filename().string();
    long long s = -1;
    char tail = 0;
    if (n.rfind("step_", 0) == 0 && e.path().extension() == ".h5" &&
        std::sscanf(n.c_str(), "step_%lld.h5%c", &s, &tail) == 1)
      steps.emplace_back(s, e.path().string());
  }
  std::sort(steps.begin(), steps.end());
  if (steps.empty()) {
    logError(fmt::format("sph render: no step_*.h5 files in '{}'", a.dir));
    return 2;
  }
  const std::string frames = a.frames.empty() ? a.dir + "/frames" : a.frames;
  if (!a.overwrite)
    for (std::size_t k = 0; k < steps.size(); k += std::size_t(a.every))
      if (fs::exists(fs::path(frames) / ("frame_" + fmt::format("{:06d}", steps[k].first) + ".png"),
                     ec)) {
        logError(fmt::format("sph render: {} already holds frame_{:06d}.png; pass --overwrite or "
                             "choose another --frames folder",
                             frames, steps[k].first));
        return 2;
      }
  Scene scene;
  std::unique_ptr<Backend> backend;
  try {
    scene = buildScene(cfg);
    backend = selectBackend(a.backend, cfg.max_block_particles, false);
  } catch (const ConfigError& e) {
    logError(e.what());
    return 2;
  }
  backend->setParams(scene.phys, scene.surf);
  std::unique_ptr<FrameWriter> writer;
  int written = 0;
  for (std::size_t k = 0; k < steps.size(); k += std::size_t(a.every)) {
    double t = 0;
    long long step = 0;
    ParticleStore s = readStep(steps[k].second, &t, &step);
    s.rho.resize(s.size(), float(cfg.rest_density));
    s.p.resize(s.size(), 0.0f);
    s.vx.resize(s.size(), 0.0f), s.vy.resize(s.size(), 0.0f), s.vz.resize(s.size(), 0.0f);
    s.id.resize(s.size(), 0);
    s.mass.assign(s.size(), float(scene.fluid_mass));
    s.kind.assign(s.size(), kFluid);
    backend->upload(s);
    backend->buildNeighbours();
    if (!writer) {
      try {
        writer = std::make_unique<FrameWriter>(cfg, frames, *backend);
      } catch (const ConfigError& e) {
        logError(e.what());
        return 2;
      }
    }
    const std::string f = writer->write(steps[k].first, *backend);
    ++written;
    logInfo(fmt::format("step {} (t = {:.4f} s, {} particles) -> {}", steps[k].first, t, s.size(), f));
  }
  logInfo(fmt::format("done: {} frames in {}", written, frames));
  return 0;
}

}  // namespace

std::function<int()> addRenderCommand(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  auto* cmd = app.add_subcommand("render", "Render PNG frames from a run's saved HDF5 steps");
  cmd->add_option("outdir", a->dir, "Output folder of a run (holds scene.toml and step_*.h5)")
      ->required();
  cmd->add_option("--set", a->sets, "Override a scene key, e.g. render.camera_position=[2,-1,1]");
  cmd->add_option("--frames", a->frames, "Folder for the PNG frames (default OUTDIR/frames)");
  cmd->add_option("--every", a->every, "Render every k-th saved step")->check(CLI::Range(1, 1000000));
  cmd->add_option("--backend", a->backend, "Surface extraction: auto, cpu or cuda")
      ->check(CLI::IsMember({"auto", "cpu", "cuda"}));
  cmd->add_flag("--overwrite", a->overwrite, "Replace existing frames");
  cmd->add_flag("-q,--quiet", a->quiet, "Print only errors");
  return [a]() { return doRender(*a); };
}

}  // namespace sph::app
