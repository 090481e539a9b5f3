// sph run SCENE: load and validate the scene, build particles, step to the end time, and write
// HDF5 + XDMF output with the resolved scene beside it.
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "app/commands.h"
#include "app/frames.h"
#include "app/run_control.h"
#include "app/estimate.h"
#include "app/run_setup.h"
#include "core/build_info.h"
#include "core/config.h"
#include "core/log.h"
#include "core/mpi_check.h"
#include "core/schema.h"
#include "io/catalyst_adaptor.h"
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
  bool dry_run = false;  // the estimate only (app/estimate.h): nothing allocated or written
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
      // Catalyst: <out>/catalyst holds what the scene's pipelines wrote (names of their own).
      if (marker && fs::is_directory(fs::path(dir) / "catalyst", ec))
        fs::remove_all(fs::path(dir) / "catalyst", ec);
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
  // Particles and memory from the lattice before anything is allocated or written: --dry-run
  // prints the estimate; a run that cannot fit (ids, host memory) is refused with the figures.
  std::string why_no_gpu;
  const bool cuda = a.backend != "cpu" && cudaDeviceCount(&why_no_gpu) > 0;
  int ranks_on_node = 1, local_rank = 0;
  {
    MPI_Comm node;
    MPI_CHECK(MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, mpiRank(), MPI_INFO_NULL,
                                  &node));
    MPI_CHECK(MPI_Comm_size(node, &ranks_on_node));
    MPI_CHECK(MPI_Comm_rank(node, &local_rank));
    MPI_CHECK(MPI_Comm_free(&node));
  }
  // The free memory of this rank's GPU (chosen from the node-local rank as the run does); ranks
  // sharing a GPU each need their share of it.
  std::size_t device_free = 0;
  if (cuda) {
    const int gpus = cudaDeviceCount(&why_no_gpu);
    const int sharing = (ranks_on_node + gpus - 1) / std::max(gpus, 1);
    device_free = cudaFreeMemory(local_rank % std::max(gpus, 1)) / std::size_t(std::max(sharing, 1));
  }
  if (a.dry_run) {
    const char* bench = std::getenv("SPH_BENCH_JSON");
    int code = 0;
    if (mpiRank() == 0)
      code = printEstimate(cfg, a.scene, mpiSize(), ranks_on_node, cuda,
                           double(device_free) / (1024.0 * 1024.0 * 1024.0), bench ? bench : "");
    MPI_CHECK(MPI_Bcast(&code, 1, MPI_INT, 0, MPI_COMM_WORLD));
    return code;
  }
  {
    int refuse = 0, any = 0;
    std::string msg;
    try {
      const RunEstimate e = estimateRun(cfg, mpiSize(), cuda);
      checkRunFits(e, MemoryLimits{hostAvailableBytes(), ranks_on_node, device_free}, a.scene);
    } catch (const ConfigError& e) {
      refuse = 1;
      msg = e.what();
    }
    MPI_CHECK(MPI_Allreduce(&refuse, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD));
    if (any) {
      if (refuse) logError(msg);
      return 2;
    }
  }
  if (cfg.render_interval > 0 && !renderAvailable()) {
    logError(fmt::format("{}: render.interval = {} asks for frames, but {}; set render.interval "
                         "= 0 or rebuild with SPH_ENABLE_EGL=ON",
                         a.scene, cfg.render_interval, renderUnavailableReason()));
    return 2;
  }
  if (cfg.has_catalyst && !CatalystAdaptor::available()) {
    logError(fmt::format("{}: [catalyst] asks for ParaView Catalyst pipelines ({}), but {}; "
                         "remove the [catalyst] section",
                         a.scene, schema::join(cfg.catalyst_scripts, ", "),
                         CatalystAdaptor::unavailableReason()));
    return 2;
  }
  return runScene(cfg, RunOptions{a.scene, out, a.backend, a.overwrite, a.gpu_debug, a.quiet,
                                  a.restart});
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
  cmd->add_flag("--dry-run", a->dry_run,
                "Print the estimate (particles, memory per rank, time step, steps, wall time with "
                "SPH_BENCH_JSON=bench.json) and exit; allocates and writes nothing");
  cmd->add_option("--restart", a->restart,
                  "Continue from a checkpoint in the existing --out folder: 'latest' or a "
                  "checkpoint file (written at any MPI rank count)");
  cmd->footer("Scene keys (section.key  type  unit  default  range  description):\n" + schemaHelp());
  return [a]() { return doRun(*a); };
}

}  // namespace sph::app
