// sph estimate SCENE: what a run would cost, before anything is allocated or written: particles
// (fluid, walls), host and device memory per rank, the first time step and the steps to time.end,
// and a wall time where `sph bench --json` figures of this machine are given (--bench FILE, or
// the file named by $SPH_BENCH_JSON). Exit 2 when the run would not fit (checkRunFits).
#include <fmt/format.h>

#include <cstdlib>

#include "app/commands.h"
#include "app/estimate.h"
#include "core/config.h"
#include "core/log.h"

namespace sph::app {

namespace {

struct EstimateArgs {
  std::string scene;
  std::vector<std::string> sets;
  int ranks = 1;
  int ranks_per_node = 0;  // 0: all ranks on this node
  std::string backend = "cpu";
  std::string bench;
  double device_gib = 0;  // free device memory to check against (GiB); 0 = not checked
};

int doEstimate(const EstimateArgs& a) {
  if (a.ranks < 1) {
    logError(fmt::format("sph estimate: --ranks {}: expected at least 1", a.ranks));
    return 2;
  }
  SceneConfig cfg;
  try {
    cfg = loadScene(a.scene, a.sets);
  } catch (const ConfigError& err) {
    logError(err.what());
    return 2;
  }
  const char* env = std::getenv("SPH_BENCH_JSON");
  return printEstimate(cfg, a.scene, a.ranks, a.ranks_per_node, a.backend == "cuda", a.device_gib,
                       !a.bench.empty() ? a.bench : env ? env : "");
}

}  // namespace

std::function<int()> addEstimateCommand(CLI::App& app) {
  auto a = std::make_shared<EstimateArgs>();
  auto* cmd = app.add_subcommand(
      "estimate", "What a run of a scene would cost (particles, memory, steps, wall time); runs nothing");
  cmd->add_option("scene", a->scene, "Scene file (TOML)")->required();
  cmd->add_option("--set", a->sets, "Override a scene key: section.key=value (repeatable)");
  cmd->add_option("--ranks", a->ranks, "MPI ranks of the run (default 1)");
  cmd->add_option("--ranks-per-node", a->ranks_per_node,
                  "Ranks sharing one node's host memory (default: all --ranks)");
  cmd->add_option("--backend", a->backend, "cpu (default) or cuda: which memory is counted")
      ->check(CLI::IsMember({"cpu", "cuda"}));
  cmd->add_option("--bench", a->bench,
                  "JSON of `sph bench --json` on the target machine, for the wall time (default "
                  "$SPH_BENCH_JSON)");
  cmd->add_option("--device-memory", a->device_gib,
                  "Free memory of one GPU in GiB to check against (e.g. 79 for an H100 80GB)");
  cmd->footer("Exit status: 0 the run fits, 2 bad input or a run that would not fit (figures "
              "in the message).");
  return [a]() { return doEstimate(*a); };
}

}  // namespace sph::app
