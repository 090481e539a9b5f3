#include "app/run_setup.h"

#include <fmt/format.h>

#include <algorithm>

#include "core/build_info.h"
#include "core/config.h"
#include "core/log.h"

namespace sph::app {

std::unique_ptr<Backend> selectBackend(const std::string& which, int max_block_particles,
                                       bool gpu_debug, bool stage_timing,
                                       int threads_per_particle, bool prune_candidates) {
  BackendOptions opt;
  opt.threads_per_particle = threads_per_particle;
  opt.prune_candidates = prune_candidates;
  opt.max_block_particles = max_block_particles;
  opt.gpu_debug = gpu_debug;
  opt.stage_timing = stage_timing;
  if (which == "cpu") return makeCpuBackend(opt);
  std::string why;
  if (cudaDeviceCount(&why) > 0) {
    auto b = makeCudaBackend(opt, &why);
    if (b) {
      logInfo(fmt::format("GPU 0: {}", cudaDeviceName(0)));
      return b;
    }
  }
  if (which == "cuda")
    throw ConfigError(fmt::format("--backend cuda: no usable CUDA device ({})", why));
  logNotice(fmt::format("no usable GPU ({}); using the CPU backend", why));
  return makeCpuBackend(opt);
}

RunMetadata runMetadata(const SceneConfig& cfg, const std::string& resolved_toml,
                        const std::string& backend) {
  RunMetadata meta;
  meta.version = SPH_VERSION;
  meta.git_hash = SPH_GIT_HASH;
  meta.scene_hash = hashText(resolved_toml);
  meta.scene_name = cfg.name;
  meta.backend = backend;
  return meta;
}

OutputFields outputFields(const SceneConfig& cfg) {
  auto has = [&](const char* f) {
    return std::find(cfg.fields.begin(), cfg.fields.end(), f) != cfg.fields.end();
  };
  OutputFields fields;
  for (const StepField& f : kStepFields)
    if (f.enabled) fields.*f.enabled = has(f.name);
  return fields;
}

}  // namespace sph::app
