#include "app/run_setup.h"

#include <fmt/format.h>

#include "core/config.h"
#include "core/log.h"

namespace sph::app {

std::unique_ptr<Backend> selectBackend(const std::string& which, int max_block_particles,
                                       bool gpu_debug, bool stage_timing,
                                       int threads_per_particle) {
  BackendOptions opt;
  opt.threads_per_particle = threads_per_particle;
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
  logInfo(fmt::format("no usable GPU ({}); using the CPU backend", why));
  return makeCpuBackend(opt);
}

}  // namespace sph::app
